#include "algos/online/plan_pipeline.h"

#include <filesystem>

#include "algos/online/methods.h"
#include "algos/online/online_loop.h"
#include "algos/planners/planner_cache.h"
#include "core/rng.h"

namespace afb::online {

planners::PlannerLoadOptions PlannerLoadOptionsFor(const OnlineConfig& config) {
  planners::PlannerLoadOptions po;
  po.updates = config.planner_updates;
  po.seed = config.planner_seed;
  po.checkpoint = config.planner_checkpoint;
  po.planner.threads = config.planner_threads;
  po.planner.rtg_target = config.rtg_target;
  po.tt.search = config.tt_search;
  po.tt.seed = SeedFor(uint64_t(config.seed), "tt-search");
  return po;
}

std::unique_ptr<planners::Planner> LoadRunPlanner(const OnlineConfig& config, RunData* data) {
  const MethodSpec& method = FindMethod(config.method);
  if (method.planner == PlannerKind::kNone) return nullptr;
  if (!config.task.has_dataset())
    Fail(
        "method {} needs a task with a dataset for its planner (--task, e.g. {}-medium); '{}' "
        "is not one",
        method.report_name, config.task.env, config.task.name);
  const planners::PlannerLoadOptions po = PlannerLoadOptionsFor(config);
  planners::PlannerProvenance prov;
  std::unique_ptr<planners::Planner> planner;
  try {
    planner = planners::LoadCachedPlanner(config.task, PlannerName(method.planner), po, &prov);
  } catch (const Error& e) {
    Fail("{}: {}", method.report_name, e.what());
  }
  data->dataset_file = std::filesystem::path(prov.dataset_path).filename().string();
  data->dataset_hash = prov.dataset_hash;
  data->planner_key = prov.planner_key;
  data->planner_file_hash = prov.planner_file_hash;
  data->planner_checkpoint_update = prov.checkpoint_update;
  return planner;
}

PlanPipeline::PlanPipeline(planners::Planner* planner, int num_envs, int obs_dim, int depth,
                           std::function<void(const float* r_g)> on_done)
    : planner_(planner), N_(num_envs), D_(obs_dim), on_done_(std::move(on_done)) {
  AFB_CHECK_GE(depth, 1, "planner pipeline depth");
  slots_.resize(size_t(depth));
  for (Slot& s : slots_) {
    s.obs.assign(size_t(D_) * N_, 0.0f);
    s.final_obs.assign(size_t(D_) * N_, 0.0f);
    s.goal.assign(size_t(D_) * N_, 0.0f);
    s.reward.assign(size_t(N_), 0.0f);
    s.r_g.assign(size_t(N_), 0.0f);
    s.ended.assign(size_t(N_), 0);
  }
  thread_ = std::thread([this] { Loop(); });
}

PlanPipeline::~PlanPipeline() {
  stop_.store(true);
  for (std::atomic<uint64_t>* a : {&begun_, &stepped_}) {
    a->fetch_add(1);
    a->notify_one();
  }
  thread_.join();
}

void PlanPipeline::StartJob(const float* obs) {
  const uint64_t j = begun_.load(std::memory_order_relaxed);
  while (j >= taken_ + slots_.size()) CollectOne();  // its slot must be free
  Slot& s = slots_[j % slots_.size()];
  std::copy_n(obs, s.obs.size(), s.obs.begin());
  begun_.store(j + 1, std::memory_order_release);
  begun_.notify_one();
}

void PlanPipeline::WaitDone(uint64_t count) {
  if (done_.load(std::memory_order_acquire) >= count) return;
  const Stopwatch watch;
  for (int spin = 0; spin < kSpins && done_.load(std::memory_order_acquire) < count; ++spin)
    __builtin_ia32_pause();
  for (uint64_t d; (d = done_.load(std::memory_order_acquire)) < count;) done_.wait(d);
  wait_s_ += watch.Seconds();
  Rethrow();
}

// Waits until a > j (or stop); false on stop.
bool PlanPipeline::Await(const std::atomic<uint64_t>& a, uint64_t j) {
  for (int spin = 0; spin < kSpins && a.load(std::memory_order_acquire) <= j; ++spin)
    __builtin_ia32_pause();
  for (uint64_t v; (v = a.load(std::memory_order_acquire)) <= j;) a.wait(v);
  return !stop_.load();
}

void PlanPipeline::Loop() {
  for (uint64_t j = 0;; ++j) {
    Slot& s = slots_[j % slots_.size()];
    if (!Await(begun_, j)) return;
    try {
      Stopwatch watch;
      planner_->Plan(s.obs.data(), s.goal.data());
      s.seconds = watch.Seconds();
      if (!Await(stepped_, j)) return;
      watch.Restart();
      GuideRewards(s.final_obs.data(), s.goal.data(), planner_->state_std(), N_, s.r_g.data());
      planner_->Observe(s.final_obs.data(), s.reward.data());
      if (std::find(s.ended.begin(), s.ended.end(), uint8_t{1}) != s.ended.end())
        planner_->Reset(s.ended);
      s.seconds += watch.Seconds();
    } catch (...) {
      error_ = std::current_exception();
      failed_.store(true, std::memory_order_release);
      done_.store(kFailed, std::memory_order_release);  // wakes a waiting loop
      done_.notify_one();
      return;
    }
    done_.store(j + 1, std::memory_order_release);
    done_.notify_one();
  }
}

std::unique_ptr<PlanPipeline> StartPlanPipeline(planners::Planner* planner, sac::SacAgent& agent,
                                                int obs_dim, int planner_lag, IntervalStats* iv) {
  if (planner == nullptr) return nullptr;
  const int N = planner->num_envs();
  auto pipe = std::make_unique<PlanPipeline>(planner, N, obs_dim, planner_lag,
                                             [&agent, iv, N](const float* rg) {
                                               agent.buffer().FillGuideRewards(rg, N);
                                               for (int i = 0; i < N; ++i)
                                                 iv->guide_reward += rg[i];
                                             });
  agent.buffer().DeferGuideRewards([p = pipe.get()] { p->CollectOne(); });
  return pipe;
}

void DrainPlanner(PlanPipeline* pipe, IntervalStats* iv) {
  if (pipe == nullptr) return;
  pipe->Drain();
  iv->planner_s += pipe->TakePlannerSeconds();
  iv->planner_wait_s += pipe->TakeWaitSeconds();
}

}  // namespace afb::online
