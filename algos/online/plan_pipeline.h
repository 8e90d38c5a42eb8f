// The planner side of an online run: the run's pretrained planner, loaded from the cache, and
// its thread, which plans for env step t while the loop acts, steps and updates, with every
// number the same as planning inline (online_loop.h).
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <thread>
#include <utility>
#include <vector>

#include "algos/online/checkpoint.h"
#include "algos/online/run_config.h"
#include "algos/planners/planner.h"
#include "algos/planners/planner_cache.h"
#include "core/error.h"
#include "core/timer.h"

namespace afb::online {

// What the planner cache is asked for a run's planner: its training length, pretraining seed,
// checkpoint and threads, and AF-Guide[TT]'s search as the run has it, sampling from
// SeedFor(run seed, "tt-search") (plans deterministic per run, different between seeds).
planners::PlannerLoadOptions PlannerLoadOptionsFor(const OnlineConfig& config);

// The run's planner: for a method with one, the cached planner of config.task's dataset
// (`afbench pretrain` makes it; its absence is an error naming that command), with `data` set to
// the dataset and planner it is (recorded in config.json); nullptr for a method without one.
std::unique_ptr<planners::Planner> LoadRunPlanner(const OnlineConfig& config, RunData* data);

// Runs the planner behind the env, on a thread of its own. Job t (one per env step, all N envs
// at once) is Plan(obs_t) -> goal, then, once step t's results are in, r_g = GuideRewards(
// final_obs_t, goal), Observe(final_obs_t, r_t) and Reset(ended_t). The loop hands over obs_t
// (Begin, or with step t-1's results) and step t's results (Step) and goes on acting, stepping
// and updating; finished jobs' r_g reach on_done in job order (Collect), and the replay buffer
// holds them as pending until then (a batch that draws a pending transition waits for it,
// ReplayBuffer::DeferGuideRewards). The planner gets the same calls with the same inputs in the
// same order as planning inline, so no number changes; only the waiting goes. At most `depth`
// jobs are in flight (depth 1: each job is waited for at the end of its step, its successor
// overlapping the update only). The waits spin briefly, then sleep on a futex
// (std::atomic::wait). An exception thrown by the planner is rethrown by the loop's next call.
class PlanPipeline {
 public:
  // on_done(r_g): one call per finished job, on the loop's thread, in job order.
  PlanPipeline(planners::Planner* planner, int num_envs, int obs_dim, int depth,
               std::function<void(const float* r_g)> on_done);
  ~PlanPipeline();
  PlanPipeline(const PlanPipeline&) = delete;
  PlanPipeline& operator=(const PlanPipeline&) = delete;

  // Whether the next job already has its obs (given with the last Step).
  bool begun() const { return begun_.load(std::memory_order_relaxed) > stepped_count_; }
  // obs (obs_dim x N) of the next job, when !begun().
  void Begin(const float* obs) {
    AFB_CHECK(!begun(), "PlanPipeline::Begin: the next job has begun");
    StartJob(obs);
  }
  // Step results of the job begun last; next_obs (or nullptr) begins the one after it.
  void Step(const float* final_obs, const float* reward, const uint8_t* ended,
            const float* next_obs) {
    AFB_CHECK(begun(), "PlanPipeline::Step before Begin");
    Slot& s = slots_[stepped_count_ % slots_.size()];
    std::copy_n(final_obs, s.final_obs.size(), s.final_obs.begin());
    std::copy_n(reward, N_, s.reward.begin());
    std::copy_n(ended, N_, s.ended.begin());
    stepped_.store(++stepped_count_, std::memory_order_release);
    stepped_.notify_one();
    if (next_obs) StartJob(next_obs);
  }
  // Takes every finished job (no waiting).
  void Collect() {
    Rethrow();
    while (taken_ < std::min(done_.load(std::memory_order_acquire), stepped_count_)) TakeOne();
    Rethrow();
  }
  // Waits for the oldest job not taken yet and takes it (there must be one that was stepped).
  void CollectOne() {
    AFB_CHECK_LT(taken_, stepped_count_, "PlanPipeline::CollectOne with no stepped job");
    WaitDone(taken_ + 1);
    TakeOne();
  }
  // Waits for every stepped job and takes them all; the planner is then idle (a begun job
  // whose step has not come yet aside: there must be none when the caller uses the planner).
  void Drain() {
    WaitDone(stepped_count_);
    Collect();
  }
  bool idle() const { return taken_ == stepped_count_ && !begun(); }
  // Seconds the planner spent on the jobs taken since the last call, and seconds the loop
  // spent waiting for it.
  double TakePlannerSeconds() { return std::exchange(planner_s_, 0.0); }
  double TakeWaitSeconds() { return std::exchange(wait_s_, 0.0); }

 private:
  struct Slot {
    std::vector<float> obs, final_obs, goal, reward, r_g;
    std::vector<uint8_t> ended;
    double seconds = 0;
  };
  static constexpr int kSpins = 2000;
  static constexpr uint64_t kFailed = ~uint64_t{0};  // done_ after the planner threw

  void StartJob(const float* obs);
  void TakeOne() {
    Slot& s = slots_[taken_ % slots_.size()];
    on_done_(s.r_g.data());
    planner_s_ += s.seconds;
    ++taken_;
  }
  void Rethrow() {
    if (failed_.load(std::memory_order_acquire) && error_)
      std::rethrow_exception(std::exchange(error_, nullptr));
  }
  void WaitDone(uint64_t count);
  // Waits until a > j (or stop); false on stop.
  bool Await(const std::atomic<uint64_t>& a, uint64_t j);
  void Loop();

  planners::Planner* planner_;
  const int N_, D_;
  std::function<void(const float*)> on_done_;
  std::vector<Slot> slots_;
  // job counts: obs given, step results given, finished by the planner, taken by the loop
  std::atomic<uint64_t> begun_{0}, stepped_{0}, done_{0};
  uint64_t stepped_count_ = 0, taken_ = 0;  // the loop's thread only
  std::atomic<bool> stop_{false}, failed_{false};
  std::exception_ptr error_;
  double planner_s_ = 0, wait_s_ = 0;
  std::thread thread_;
};

// The run's planner thread (nullptr without a planner): a PlanPipeline of planner_lag jobs
// whose r_g fill the agent's replay buffer and add to iv->guide_reward as they finish, the
// buffer set to wait for a pending r_g a batch draws. Declared after the planner and the agent,
// so that it goes first.
std::unique_ptr<PlanPipeline> StartPlanPipeline(planners::Planner* planner, sac::SacAgent& agent,
                                                int obs_dim, int planner_lag, IntervalStats* iv);

// Waits for every job of `pipe` (nullptr: none) to finish and adds the planner's seconds and the
// loop's waiting to iv: the planner is then idle (evaluations, checkpoints, the end).
void DrainPlanner(PlanPipeline* pipe, IntervalStats* iv);

}  // namespace afb::online
