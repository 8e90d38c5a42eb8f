#include "algos/online/online_loop.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>
#include <unistd.h>
#include <utility>

#include "algos/nn/gemm.h"
#include "algos/online/methods.h"
#include "algos/online/run_folder.h"
#include "algos/planners/planner_cache.h"
#include "algos/sac/sac.h"
#include "envs/env.h"
#include "envs/env_spec.h"
#include "reports/metric_sink.h"
#include "core/atomic_file.h"
#include "core/binary_io.h"
#include "core/error.h"
#include "core/rng.h"
#include "core/timer.h"
#include "datasets/tasks.h"

namespace afb::online {
namespace {

namespace fs = std::filesystem;

constexpr const char kLoopMagic[] = "AFBLOOP1";
constexpr uint32_t kLoopVersion = 3;  // 2: planner state after the env states; 3: interval sums

// Appends one line to events.log (best effort; never fails a run).
void LogEvent(const std::string& run_dir, const std::string& line) {
  std::ofstream f(run_dir + "/events.log", std::ios::app);
  f << line << "\n";
}

// Averages of the update statistics since the last log.
struct TrainStats {
  double critic = 0, actor = 0, alpha = 0, q = 0, guide = 0, guide_q = 0;
  int64_t n = 0;
  void Save(BinaryWriter& w) const {
    for (double v : {critic, actor, alpha, q, guide, guide_q}) w.Put<double>(v);
    w.Put<int64_t>(n);
  }
  void Load(BinaryReader& r) {
    for (double* v : {&critic, &actor, &alpha, &q, &guide, &guide_q}) *v = r.Get<double>();
    n = r.Get<int64_t>();
  }
  void Add(const sac::SacStats& s) {
    critic += s.critic_loss;
    actor += s.actor_loss;
    alpha += s.alpha;
    q += s.q_mean;
    guide += s.guide_loss;
    guide_q += s.guide_q_mean;
    ++n;
  }
};

// Sums since the last progress row: guiding rewards, ended training episodes, phase times.
struct IntervalStats {
  double guide_reward = 0, episode_return = 0;
  int64_t env_steps = 0, episodes = 0;
  double env_s = 0, planner_s = 0, planner_wait_s = 0, update_s = 0;
  void Save(BinaryWriter& w) const {
    for (double v : {guide_reward, episode_return, env_s, planner_s, planner_wait_s, update_s})
      w.Put<double>(v);
    w.Put<int64_t>(env_steps);
    w.Put<int64_t>(episodes);
  }
  void Load(BinaryReader& r) {
    for (double* v : {&guide_reward, &episode_return, &env_s, &planner_s, &planner_wait_s,
                      &update_s})
      *v = r.Get<double>();
    env_steps = r.Get<int64_t>();
    episodes = r.Get<int64_t>();
  }
};

// The first non-finite quantity of an update, or nullptr.
const char* NonFinite(const sac::SacStats& s) {
  if (!std::isfinite(s.critic_loss)) return "critic loss";
  if (!std::isfinite(s.actor_loss)) return "actor loss";
  if (!std::isfinite(s.q_mean)) return "Q value";
  if (!std::isfinite(s.alpha) || !std::isfinite(s.alpha_loss)) return "entropy coefficient";
  if (!std::isfinite(s.guide_loss)) return "guide critic loss";
  if (!std::isfinite(s.guide_q_mean)) return "guide Q value";
  return nullptr;
}

double NonFiniteValue(const sac::SacStats& s) {
  for (double v : {s.critic_loss, s.actor_loss, s.q_mean, s.alpha, s.alpha_loss, s.guide_loss,
                   s.guide_q_mean})
    if (!std::isfinite(v)) return v;
  return 0;
}

// The first parameter block of the agent holding a non-finite value, or nullptr.
const char* NonFiniteParams(sac::SacAgent& agent, bool guided) {
  auto bad = [](const nn::ParamStore<float>& ps) {
    const float* p = ps.params();
    for (int64_t i = 0; i < ps.size(); ++i)
      if (!std::isfinite(p[i])) return true;
    return false;
  };
  if (bad(agent.actor())) return "actor parameters";
  if (bad(agent.critic(0)) || bad(agent.critic(1))) return "critic parameters";
  if (guided && bad(agent.guide())) return "guide critic parameters";
  return nullptr;
}

// The same run: equal config.json contents except for the commit that wrote them.
bool SameRunConfig(const std::string& old_json, const std::string& new_json,
                   const std::string& path) {
  nlohmann::ordered_json a, b;
  try {
    a = nlohmann::ordered_json::parse(old_json);
    b = nlohmann::ordered_json::parse(new_json);
  } catch (const std::exception& e) {
    Fail("{}: not a config file ({}); pass --overwrite to replace the run folder", path,
         e.what());
  }
  for (const char* k : {"commit", "gemm"}) {  // gemm: the folder's own is used (RunGemm)
    a.erase(k);
    b.erase(k);
  }
  return a == b;
}

// The old run's total_steps when the folder's config (old_json) differs from `config` (whose
// config.json contents are new_json) only by a smaller total_steps, else 0. Extending must keep
// the replay capacity, so a run whose capacity follows total_steps (buffer_size 0) cannot be
// extended.
int64_t ExtensionOf(const std::string& old_json, const std::string& new_json,
                    const OnlineConfig& config) {
  nlohmann::ordered_json a = nlohmann::ordered_json::parse(old_json, nullptr, false);
  nlohmann::ordered_json b = nlohmann::ordered_json::parse(new_json);
  if (a.is_discarded() || !a.contains("total_steps") || !a["total_steps"].is_number_integer())
    return 0;
  const int64_t old_total = a["total_steps"].get<int64_t>();
  if (old_total >= config.total_steps) return 0;
  for (const char* k : {"commit", "gemm", "total_steps"}) {
    a.erase(k);
    b.erase(k);
  }
  if (a != b) return 0;
  AFB_CHECK(config.buffer_size > 0,
            "run folder {}: its replay capacity is its --steps ({}, buffer_size 0), so it cannot "
            "be extended to {} steps with the same numbers; start a new run with --buffer-size",
            config.run_dir, old_total, config.total_steps);
  return old_total;
}

std::string Hex64(uint64_t h) { return fmt::format("{:016x}", h); }

// A run resumed (or extended) must train on the data it started with: its recorded dataset and
// planner are compared with the ones the cache gives now, and a difference names both.
void CheckSameData(const std::string& old_json, const RunData& now, const std::string& dir) {
  const nlohmann::json old = nlohmann::json::parse(old_json, nullptr, false);
  if (old.is_discarded()) return;  // not a config file: SameRunConfig reports it
  if (!old.contains("data") || !old["data"].is_object())
    Fail("run folder {} does not record the dataset and planner it trained on; pass --overwrite "
         "to start it again (config.json)", dir);
  const nlohmann::json& d = old["data"];
  const auto text = [&](const char* k) { return d.value(k, std::string("?")); };
  const bool same_data = text("dataset_hash") == Hex64(now.dataset_hash);
  const bool same_planner = text("planner_key") == Hex64(now.planner_key) &&
                            text("planner_file_hash") == Hex64(now.planner_file_hash) &&
                            d.value("planner_checkpoint_update", int64_t{-1}) ==
                                now.planner_checkpoint_update;
  if (same_data && same_planner) return;
  Fail("run folder {} trained on dataset {} {} with planner key {} file {} (update {}), but the "
       "cache now gives {}; resuming would mix two runs (--overwrite starts it again) "
       "(config.json)",
       dir, text("dataset_file"), text("dataset_hash"), text("planner_key"),
       text("planner_file_hash"), d.value("planner_checkpoint_update", int64_t{-1}), now.ToText());
}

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
  ~PlanPipeline() {
    stop_.store(true);
    for (std::atomic<uint64_t>* a : {&begun_, &stepped_}) {
      a->fetch_add(1);
      a->notify_one();
    }
    thread_.join();
  }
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

  void StartJob(const float* obs) {
    const uint64_t j = begun_.load(std::memory_order_relaxed);
    while (j >= taken_ + slots_.size()) CollectOne();  // its slot must be free
    Slot& s = slots_[j % slots_.size()];
    std::copy_n(obs, s.obs.size(), s.obs.begin());
    begun_.store(j + 1, std::memory_order_release);
    begun_.notify_one();
  }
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
  void WaitDone(uint64_t count) {
    if (done_.load(std::memory_order_acquire) >= count) return;
    const Stopwatch watch;
    for (int spin = 0; spin < kSpins && done_.load(std::memory_order_acquire) < count; ++spin)
      __builtin_ia32_pause();
    for (uint64_t d; (d = done_.load(std::memory_order_acquire)) < count;) done_.wait(d);
    wait_s_ += watch.Seconds();
    Rethrow();
  }
  // Waits until a > j (or stop); false on stop.
  bool Await(const std::atomic<uint64_t>& a, uint64_t j) {
    for (int spin = 0; spin < kSpins && a.load(std::memory_order_acquire) <= j; ++spin)
      __builtin_ia32_pause();
    for (uint64_t v; (v = a.load(std::memory_order_acquire)) <= j;) a.wait(v);
    return !stop_.load();
  }
  void Loop() {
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

// Position of the agent in a maze observation.
inline float X(const float* obs) { return obs[0]; }
inline float Y(const float* obs) { return obs[1]; }

}  // namespace

void GuideRewards(const float* next_obs, const float* goal, std::span<const float> sigma,
                  int num_envs, float* r_g) {
  const size_t D = sigma.size();
  for (int e = 0; e < num_envs; ++e) {
    double sum = 0;
    for (size_t d = 0; d < D; ++d) {
      const double z = (double(next_obs[e * D + d]) - double(goal[e * D + d])) / double(sigma[d]);
      sum += z * z;
    }
    r_g[e] = float(-std::sqrt(sum));
  }
}

void OnlineConfig::Validate() const {
  AFB_CHECK(!run_dir.empty(), "a run folder is required");
  AFB_CHECK_GT(total_steps, 0, "--steps");
  AFB_CHECK_GT(num_envs, 0, "--num-envs");
  AFB_CHECK_GE(learning_starts, 0, "--learning-starts");
  AFB_CHECK_GT(train_every, 0, "--train-every");
  AFB_CHECK_GT(eval_every, 0, "--eval-every");
  AFB_CHECK_GT(eval_episodes, 0, "--eval-episodes");
  AFB_CHECK_GE(checkpoint_every, 0, "--checkpoint-every");
  AFB_CHECK_GE(buffer_size, 0, "--buffer-size");
  AFB_CHECK_GT(batch_size, 0, "--batch-size");
  AFB_CHECK(std::isnan(target_entropy) || (std::isfinite(target_entropy) && target_entropy != 0),
            "--target-entropy must be a finite, non-zero number (got {}; leave it out for -|A|)",
            target_entropy);
  AFB_CHECK(init == "torch" || init == "orthogonal",
            "--init must be torch or orthogonal (got '{}')", init);
  AFB_CHECK_GT(threads, 0, "--threads");
  AFB_CHECK_GE(planner_updates, 0, "--planner-updates");
  AFB_CHECK_GE(planner_checkpoint, 0, "--planner-checkpoint");
  AFB_CHECK_GT(planner_threads, 0, "--planner-threads");
  AFB_CHECK_GT(planner_lag, 0, "planner lag");
  AFB_CHECK(eval_every % num_envs == 0, "--eval-every ({}) must be a multiple of --num-envs ({})",
            eval_every, num_envs);
  const int64_t capacity = buffer_size > 0 ? buffer_size : total_steps;
  AFB_CHECK(batch_size <= capacity,
            "--batch-size {} is larger than the replay capacity {} (--buffer-size, or --steps "
            "when it is 0); it must be at most the capacity",
            batch_size, capacity);
  // The replay buffer is allocated whole: refuse one the machine cannot hold before anything is
  // written (a float row per transition: obs, next obs, action, reward, r_g, done).
  {
    const envs::EnvSpec spec = envs::MakeEnvSpec(env);
    const double bytes = double(capacity) * 4.0 * (2.0 * spec.obs_dim + spec.act_dim + 3.0);
    const double ram = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGE_SIZE));
    AFB_CHECK(ram <= 0 || bytes <= 0.8 * ram,
              "a replay capacity of {} transitions needs {:.1f} GB, more than this machine's {:.1f} "
              "GB of memory allows (--steps, or --buffer-size to cap the capacity)",
              capacity, bytes / 1e9, ram / 1e9);
  }
  const MethodSpec& m = FindMethod(method);
  if (m.planner == PlannerKind::kTrajectory) tt_search.Validate();
  if (!std::isnan(beta)) {
    AFB_CHECK(m.guide != sac::GuideMode::kNone, "--beta: method {} has no guidance to weight",
              m.report_name);
    AFB_CHECK(std::isfinite(beta), "--beta must be a finite number (got {})", beta);
  }
}

double OnlineConfig::EffectiveBeta() const {
  return std::isnan(beta) ? FindMethod(method).beta : beta;
}

std::string RunData::ToText() const {
  return fmt::format("dataset {} {}, planner key {} file {} (update {})", dataset_file,
                     Hex64(dataset_hash), Hex64(planner_key), Hex64(planner_file_hash),
                     planner_checkpoint_update);
}

std::string OnlineConfig::ToJson(const RunData* data) const {
  const MethodSpec& m = FindMethod(method);
  nlohmann::ordered_json j;
  j["task"] = task;
  j["env"] = env;
  j["method"] = method;
  j["seed"] = seed;
  j["total_steps"] = total_steps;
  j["num_envs"] = num_envs;
  j["learning_starts"] = learning_starts;
  j["train_every"] = train_every;
  j["eval_every"] = eval_every;
  j["eval_episodes"] = eval_episodes;
  j["checkpoint_every"] = checkpoint_every;
  j["buffer_size"] = buffer_size;
  j["batch_size"] = batch_size;
  if (capsule_inertia == envs::CapsuleInertia::kLegacy) j["capsule_inertia"] = "legacy";
  if (!std::isnan(target_entropy)) j["target_entropy"] = target_entropy;
  if (init != "torch") j["init"] = init;
  j["ref_min"] = ref_min;
  j["ref_max"] = ref_max;
  j["planner"] = PlannerName(m.planner);
  j["guide"] = sac::GuideModeName(m.guide);
  j["beta"] = EffectiveBeta();
  j["planner_updates"] = planner_updates;
  j["planner_checkpoint"] = planner_checkpoint;
  j["planner_seed"] = planner_seed;
  if (m.planner == PlannerKind::kTrajectory) {  // only here: the other methods' files unchanged
    nlohmann::ordered_json tt;
    for (const TtSearchField& f : kTtSearchFields) tt[f.key] = tt_search.*f.member;
    j["tt_search"] = tt;
  }
  if (data != nullptr) {
    nlohmann::ordered_json d;
    d["dataset_file"] = data->dataset_file;
    d["dataset_hash"] = Hex64(data->dataset_hash);
    d["planner_key"] = Hex64(data->planner_key);
    d["planner_file_hash"] = Hex64(data->planner_file_hash);
    d["planner_checkpoint_update"] = data->planner_checkpoint_update;
    j["data"] = d;
  }
  j["preset"] = preset;
  j["commit"] = commit;
  j["gemm"] = RunGemm();
  j["afbench_version"] = AFB_VERSION;
  return j.dump(2) + "\n";
}

std::string OnlineConfig::RunGemm() const {
  const std::string path = run_dir + "/config.json";
  if (!overwrite && !run_dir.empty() && fs::exists(path)) {
    try {
      return nlohmann::json::parse(ReadFile(path)).value("gemm", std::string("eigen"));
    } catch (const std::exception&) {
      // not a config file: RunOnline reports it
    }
  }
  return gemm.empty() ? nn::GemmBackendName(nn::CurrentGemmBackend()) : gemm;
}

OnlineResult RunOnline(const OnlineConfig& config) {
  config.Validate();
  // SIGTERM / SIGINT from here on: the loop checkpoints the current step, then stops. First, so
  // that every thread the run starts has them blocked (run_folder.h).
  const StopSignals stop_signals;
  const MethodSpec& method = FindMethod(config.method);
  Stopwatch wall;
  OnlineResult result;

  // --- the planner (methods that have one): the cached, pretrained one for the task ---
  std::unique_ptr<planners::Planner> planner;
  RunData run_data;
  if (method.planner != PlannerKind::kNone) {
    const TaskSpec* task = nullptr;
    for (const TaskSpec& t : AllTasks())
      if (t.name == config.task) task = &t;
    if (task == nullptr)
      Fail("method {} needs a task with a dataset for its planner (--task, e.g. {}-medium); '{}' "
           "is not one",
           method.report_name, config.env, config.task);
    planners::PlannerLoadOptions po;
    po.updates = config.planner_updates;
    po.seed = config.planner_seed;
    po.checkpoint = config.planner_checkpoint;
    po.planner.threads = config.planner_threads;
    if (method.planner == PlannerKind::kTrajectory) {
      po.tt = TtPlannerOptionsFor(config.tt_search, config.seed);
    }
    planners::PlannerProvenance prov;
    try {
      planner = planners::LoadCachedPlanner(task->name, PlannerName(method.planner), po, &prov);
    } catch (const Error& e) {
      Fail("{}: {}", method.report_name, e.what());
    }
    run_data.dataset_file = fs::path(prov.dataset_path).filename().string();
    run_data.dataset_hash = prov.dataset_hash;
    run_data.planner_key = prov.planner_key;
    run_data.planner_file_hash = prov.planner_file_hash;
    run_data.planner_checkpoint_update = prov.checkpoint_update;
  }
  const RunData* data = planner ? &run_data : nullptr;

  // --- run folder: a different config in it is an error, a finished run is not redone ---
  const std::string& dir = config.run_dir;
  const std::string ckpt_dir = dir + "/checkpoint";
  const std::string config_json = config.ToJson(data);
  const std::string gemm_name = config.RunGemm();
  nn::GemmBackend gemm;
  if (!nn::ParseGemmBackend(gemm_name, &gemm) || !nn::GemmBackendAvailable(gemm))
    Fail("run {}: matrix kernel '{}' is not available in this build (it has: {})", dir,
         gemm_name, nn::GemmBackendsAvailable());
  const nn::ScopedGemmBackend gemm_scope(gemm);
  // The folder: one writer at a time; --overwrite clears only afbench's own run folder.
  if (config.overwrite) {
    std::error_code ec;
    if (fs::exists(dir, ec) && !fs::is_empty(dir, ec) && !IsRunFolder(dir)) ClearRunFolder(dir);
  }
  MakeDirs(dir);
  const RunLock lock(dir);
  if (config.overwrite) {
    ClearRunFolder(dir);
  } else if (const std::optional<RunFailure> f = ReadFailure(dir)) {
    Fail("run folder {} {} at env step {} ({} {}); --overwrite starts it again ({}/failed.json)",
         dir, f->reason, f->step, f->quantity, f->value, dir);
  }
  MakeDirs(ckpt_dir);
  if (fs::exists(dir + "/config.json")) {
    const std::string old_json = ReadFile(dir + "/config.json");
    if (data != nullptr) CheckSameData(old_json, run_data, dir);
    const int64_t extend_from = ExtensionOf(old_json, config_json, config);
    if (extend_from > 0) {
      AFB_CHECK(config.extend,
                "run folder {} holds a run of {} env steps; pass --extend to continue it to {} "
                "(or --overwrite to replace it)",
                dir, extend_from, config.total_steps);
      WriteFileAtomic(dir + "/config.json", config_json);
      LogEvent(dir, fmt::format("extend total_steps={}->{} commit={}", extend_from,
                                config.total_steps, config.commit));
    } else if (!SameRunConfig(old_json, config_json, dir + "/config.json")) {
      if (method.planner == PlannerKind::kTrajectory &&
          !nlohmann::json::parse(old_json, nullptr, false).contains("tt_search"))
        Fail(
            "run folder {} holds an AF-Guide[TT] run from before its search settings were "
            "recorded (it searched with beam 32 x 2, horizon 5 and sampling seed 0); pass "
            "--overwrite to replace it or choose another --run-dir",
            dir);
      Fail(
          "run folder {} holds a run with a different config; pass --overwrite to replace it "
          "or choose another --run-dir",
          dir);
    }
  } else {
    WriteFileAtomic(dir + "/config.json", config_json);
  }

  // --- envs, agent, generators ---
  envs::EnvOptions train_options;
  train_options.num_threads = config.threads;
  train_options.capsule_inertia = config.capsule_inertia;
  envs::BatchedEnv env(config.env, config.num_envs, train_options);
  envs::EnvOptions eval_options = train_options;
  envs::BatchedEnv eval_env(config.env, config.eval_episodes, eval_options);
  const envs::EnvSpec& spec = env.spec();
  const int N = config.num_envs, A = spec.act_dim, D = spec.obs_dim;
  if (planner) {
    AFB_CHECK_EQ(planner->obs_dim(), D, "planner state size vs the env's observation size");
    planner->Allocate(N);
  }

  sac::SacConfig sc;
  sc.obs_dim = D;
  sc.act_dim = A;
  sc.batch_size = config.batch_size;
  sc.buffer_size = config.buffer_size > 0 ? config.buffer_size : config.total_steps;
  sc.guide = method.guide;
  sc.beta = config.EffectiveBeta();
  if (!std::isnan(config.target_entropy)) sc.target_entropy = config.target_entropy;
  sc.init = config.init;
  sc.num_threads = config.threads;
  sc.seed = SeedFor(config.seed, "sac");
  sac::SacAgent agent(sc);
  Rng act_rng(SeedFor(config.seed, "actions"));  // exploration: random and policy samples
  const uint64_t eval_seed = SeedFor(config.seed, "eval");

  // Per-step buffers, allocated once.
  envs::StepBatch batch = env.MakeBatch();
  nn::Mat<float> obs(D, N), actions(A, N);
  std::vector<uint8_t> ended(N, 0);
  std::vector<double> episode_return(N, 0.0);
  int64_t step = 0;        // env steps taken
  int64_t eval_index = 0;  // evaluations done

  // --- resume from the last checkpoint ---
  const int64_t ckpt_every = config.checkpoint_every == 0
                                 ? 0
                                 : (config.checkpoint_every + config.eval_every - 1) /
                                       config.eval_every * config.eval_every;
  const std::string latest_path = ckpt_dir + "/LATEST";
  TrainStats stats;
  IntervalStats iv;
  // Reads generation `at` (agent, then the loop's state) over everything above.
  auto load_checkpoint = [&](int64_t at) {
    agent.Load(fmt::format("{}/agent-{}.bin", ckpt_dir, at));
    const std::string loop_path = fmt::format("{}/loop-{}.bin", ckpt_dir, at);
    const std::string payload = LoadBinaryFile(loop_path, kLoopMagic, kLoopVersion, "checkpoint");
    BinaryReader r(payload, loop_path);
    step = r.Get<int64_t>();
    eval_index = r.Get<int64_t>();
    act_rng.set_state(r.Get<Rng::State>());
    r.GetArrayExact(episode_return.data(), N);
    env.Reset(0, &batch);  // shapes; every env state is overwritten below
    for (int i = 0; i < N; ++i) {
      envs::EnvState s;
      s.Deserialize(r);
      env.SetState(i, s);
      env.Observe(i, batch.obs.col(i).data());
    }
    const bool had_planner = r.Get<uint8_t>() != 0;
    if (had_planner != (planner != nullptr))
      Fail("{}: checkpoint {} planner state, method {} {} one", loop_path,
           had_planner ? "has" : "has no", method.report_name, planner ? "needs" : "has no");
    if (planner) planner->LoadState(r);
    stats.Load(r);
    iv.Load(r);
    if (r.Remaining()) Fail("{}: {} unexpected trailing bytes", loop_path, r.Remaining());
    AFB_CHECK_EQ(step, at, "checkpoint step");
  };
  // The newest generation LATEST names, else the one before it (two are kept).
  std::vector<int64_t> candidates;
  if (fs::exists(latest_path)) {
    const std::string latest = ReadFile(latest_path);
    int64_t at = -1;
    try {
      at = std::stoll(latest);
    } catch (const std::exception&) {
    }
    if (at >= 0) candidates.push_back(at);
    std::vector<int64_t> steps = CheckpointSteps(ckpt_dir);
    for (auto it = steps.rbegin(); it != steps.rend(); ++it)
      if (at < 0 || *it < at) candidates.push_back(*it);
    if (candidates.empty())
      Fail("{}: corrupt checkpoint pointer '{}' and no checkpoint to fall back on; pass "
           "--overwrite to start again",
           latest_path, latest);
  }
  if (!candidates.empty()) {
    std::string first_error;
    bool loaded = false;
    for (size_t k = 0; k < candidates.size() && !loaded; ++k) {
      try {
        load_checkpoint(candidates[k]);
        loaded = true;
      } catch (const std::exception& e) {
        if (first_error.empty()) first_error = e.what();
        if (k + 1 < candidates.size())
          std::fprintf(stderr,
                       "afbench: warning: checkpoint at step %lld cannot be read (%s); resuming "
                       "from the one at step %lld\n",
                       static_cast<long long>(candidates[k]), e.what(),
                       static_cast<long long>(candidates[k + 1]));
      }
    }
    if (!loaded) Fail("cannot resume {}: {}", dir, first_error);
    result.resumed = true;
    LogEvent(dir, fmt::format("resume step={} commit={}", step, config.commit));
  } else {
    env.Reset(SeedFor(config.seed, "train"), &batch);
    LogEvent(dir,
             fmt::format("start method={} seed={} steps={} beta={}{} commit={}", method.report_name,
                         config.seed, config.total_steps, config.EffectiveBeta(),
                         method.planner == PlannerKind::kTrajectory
                             ? fmt::format(" tt_search=\"{}\"", config.tt_search.Describe())
                             : std::string(),
                         config.commit));
  }
  reports::MetricSink sink(dir + "/progress.csv", config.task, method.report_name, config.seed,
                           result.resumed ? step : -1);
  if (step >= config.total_steps) {
    result.already_finished = true;
    result.env_steps = step;
    return result;
  }

  std::unique_ptr<PlanPipeline> pipe;  // the planner's thread (set up below)
  auto save_checkpoint = [&] {
    AFB_CHECK(!pipe || pipe->idle(), "checkpoint while the planner is planning");
    agent.Save(fmt::format("{}/agent-{}.bin", ckpt_dir, step));
    BinaryWriter w;
    w.Put<int64_t>(step);
    w.Put<int64_t>(eval_index);
    w.Put(act_rng.state());
    w.PutArray(episode_return.data(), N);
    for (int i = 0; i < N; ++i) env.GetState(i).Serialize(w);
    w.Put<uint8_t>(planner != nullptr);
    if (planner) planner->SaveState(w);
    stats.Save(w);
    iv.Save(w);
    const std::string loop_path = fmt::format("{}/loop-{}.bin", ckpt_dir, step);
    SaveBinaryFile(loop_path, kLoopMagic, kLoopVersion, w.bytes());
    sink.Flush();
    // the new generation must read back before the older one goes
    sac::SacAgent::VerifyCheckpoint(fmt::format("{}/agent-{}.bin", ckpt_dir, step));
    LoadBinaryFile(loop_path, kLoopMagic, kLoopVersion, "checkpoint");
    WriteFileAtomic(latest_path, std::to_string(step));
    PruneCheckpoints(ckpt_dir, step);
    LogEvent(dir, fmt::format("checkpoint step={}", step));
  };

  const bool scored = config.ref_max > config.ref_min;
  auto policy = [&](nn::CMatRef<float> o, nn::MatRef<float> a) {
    Rng unused(0);
    agent.Act(o, /*deterministic=*/true, unused, a);
  };

  // The final evaluation of a maze task also records every episode's path, and for episode 0
  // the planner's targets: the training planner's state is set aside, the planner follows
  // eval env 0 alone, then its state is restored exactly (the Planner checkpoint contract).
  auto evaluate_with_trajectories = [&](uint64_t seed) {
    const int E = config.eval_episodes;
    std::vector<std::vector<std::array<float, 2>>> path(E);
    std::vector<std::array<float, 2>> targets;
    std::vector<uint8_t> done(E, 0);
    BinaryWriter saved;
    std::vector<float> goal0(D);
    if (planner) {
      planner->SaveState(saved);
      planner->Allocate(1);
    }
    auto eval_policy = [&](nn::CMatRef<float> o, nn::MatRef<float> a) {
      for (int i = 0; i < E; ++i)
        if (path[i].empty()) path[i].push_back({X(o.col(i).data()), Y(o.col(i).data())});
      if (planner && !done[0]) {
        planner->Plan(o.col(0).data(), goal0.data());
        targets.push_back({X(goal0.data()), Y(goal0.data())});
      }
      policy(o, a);
    };
    auto after_step = [&](const envs::StepBatch& b) {
      for (int i = 0; i < E; ++i) {
        if (done[i]) continue;
        path[i].push_back({X(b.final_obs.col(i).data()), Y(b.final_obs.col(i).data())});
        if (i == 0 && planner) planner->Observe(b.final_obs.col(0).data(), &b.reward[0]);
        done[i] = b.terminated[i] || b.truncated[i];
      }
    };
    const EvalResult ev = Evaluate(eval_env, seed, eval_policy, after_step);
    if (planner) {
      planner->Allocate(N);
      BinaryReader r(saved.bytes(), "planner state");
      planner->LoadState(r);
    }
    std::string csv = std::string(kTrajectoriesHeader) + "\n";
    for (int i = 0; i < E; ++i)
      for (size_t k = 0; k < path[i].size(); ++k) {
        csv += fmt::format("{},{},{},{},{},", method.report_name, i, k, path[i][k][0],
                           path[i][k][1]);
        if (i == 0 && k < targets.size() && k + 1 < path[i].size())
          csv += fmt::format("{},{}", targets[k][0], targets[k][1]);
        else
          csv += ",";
        csv += "\n";
      }
    WriteFileAtomic(dir + "/trajectories.csv", csv);
    return ev;
  };

  ProgressBar bar(fmt::format("{} {} seed {}", config.task, method.report_name, config.seed),
                  config.total_steps, config.progress);
  bar.Update(step);
  Stopwatch interval, phase;
  std::string status;

  // Planning runs behind the env on its own thread (declared after the planner and the agent:
  // destroyed first). Its r_g reach the replay buffer as the jobs finish.
  if (planner) {
    pipe = std::make_unique<PlanPipeline>(
        planner.get(), N, D, config.planner_lag, [&](const float* rg) {
          agent.buffer().FillGuideRewards(rg, N);
          for (int i = 0; i < N; ++i) iv.guide_reward += rg[i];
        });
    agent.buffer().DeferGuideRewards([&] { pipe->CollectOne(); });
  }
  auto drain_planner = [&] {
    if (!pipe) return;
    pipe->Drain();
    iv.planner_s += pipe->TakePlannerSeconds();
    iv.planner_wait_s += pipe->TakeWaitSeconds();
  };

  // A non-finite update or parameter stops the run at once: the folder is marked failed and the
  // last good checkpoint stays.
  auto diverged = [&](const char* what, double value) {
    MarkFailed(dir, {.reason = "diverged", .step = step, .quantity = what, .value = value});
    LogEvent(dir, fmt::format("diverged step={} quantity=\"{}\" value={}", step, what, value));
    const std::string kept = fs::exists(latest_path) ? ReadFile(latest_path) : "none";
    Fail("run diverged at env step {}: {} is {}; the run folder is marked failed, its last good "
         "checkpoint (step {}) is kept ({})",
         step, what, value, kept, dir);
  };

  // --- the loop: plan, act, step, guide reward, store, update, evaluate, checkpoint ---
  while (step < config.total_steps) {
    // Plan: the planner's target s~(t+1) for every env from obs_t, on the planner's thread
    // (usually handed over with the last step's results).
    obs = batch.obs;
    if (pipe && !pipe->begun()) pipe->Begin(obs.data());

    // Act: uniform random actions until learning_starts, then the stochastic policy.
    if (step < config.learning_starts) {
      for (int i = 0; i < N; ++i)
        for (int k = 0; k < A; ++k) actions(k, i) = static_cast<float>(act_rng.Uniform(-1, 1));
    } else {
      agent.Act(obs, /*deterministic=*/false, act_rng, actions);
    }

    // Step; the replay buffer gets the real final observation of ended episodes, and r_g is
    // measured against it (by the planner's job for this step; pending in the buffer till then).
    phase.Restart();
    env.Step(actions, &batch);
    iv.env_s += phase.Seconds();
    // (r_g nullptr: pending until the planner's job gives it, or 0 without a planner)
    agent.buffer().Add(obs, actions, batch.reward.data(), batch.final_obs,
                       batch.terminated.data(), nullptr);
    for (int i = 0; i < N; ++i) {
      episode_return[i] += batch.reward[i];
      ended[i] = batch.terminated[i] || batch.truncated[i];
      if (ended[i]) {
        iv.episode_return += episode_return[i];
        ++iv.episodes;
        episode_return[i] = 0;
      }
    }
    // The step's results go to the planner's job, with obs_t+1 for the next one unless an
    // evaluation (and maybe a checkpoint of the planner's state) or the end comes first.
    // A stop asked for now takes effect at the end of this step (the planner gets no next job).
    const bool stop = StopSignals::Requested() && step + N < config.total_steps;
    if (pipe) {
      const bool next =
          (step + N) % config.eval_every != 0 && step + N < config.total_steps && !stop;
      pipe->Step(batch.final_obs.data(), batch.reward.data(), ended.data(),
                 next ? batch.obs.data() : nullptr);
      pipe->Collect();
    }

    // Update: one gradient step at every env step t >= learning_starts with t % every == 0.
    phase.Restart();
    for (int64_t t = step; t < step + N; ++t)
      if (t >= config.learning_starts && t % config.train_every == 0) {
        const sac::SacStats s = agent.TrainStep();
        if (const char* bad = NonFinite(s)) [[unlikely]] {
          step = t;
          diverged(bad, NonFiniteValue(s));
        }
        stats.Add(s);
      }
    iv.update_s += phase.Seconds();
    step += N;
    iv.env_steps += N;
    if (config.on_step) config.on_step(step);

    // Evaluate and log (the planner idle: every job of the interval taken).
    if (step % config.eval_every == 0) {
      drain_planner();
      const bool final_eval = step + config.eval_every > config.total_steps;
      phase.Restart();
      const uint64_t seed = SeedFor(eval_seed, eval_index++);
      const EvalResult ev = final_eval && spec.has_goal ? evaluate_with_trajectories(seed)
                                                        : Evaluate(eval_env, seed, policy);
      const double eval_s = phase.Seconds();
      const double t = wall.Seconds();
      sink.Log(step, kEvalReturn, ev.mean_return, t);
      sink.Log(step, kEvalReturnStd, ev.std_return, t);
      sink.Log(step, kEvalLength, ev.mean_length, t);
      if (spec.has_goal) sink.Log(step, kEvalSuccess, ev.success_rate, t);
      const double score =
          scored ? 100.0 * (ev.mean_return - config.ref_min) / (config.ref_max - config.ref_min)
                 : 0.0;
      if (scored) sink.Log(step, kEvalScore, score, t);
      if (iv.episodes > 0) sink.Log(step, kTrainEpisodeReturn, iv.episode_return / iv.episodes, t);
      if (stats.n > 0) {
        sink.Log(step, kTrainCriticLoss, stats.critic / stats.n, t);
        sink.Log(step, kTrainActorLoss, stats.actor / stats.n, t);
        sink.Log(step, kTrainAlpha, stats.alpha / stats.n, t);
        sink.Log(step, kTrainQMean, stats.q / stats.n, t);
        if (method.guide == sac::GuideMode::kCritic) {
          sink.Log(step, kTrainGuideLoss, stats.guide / stats.n, t);
          sink.Log(step, kTrainGuideQMean, stats.guide_q / stats.n, t);
        }
        sink.Log(step, kTimeUpdateMs, 1e3 * iv.update_s / stats.n, t);
      }
      if (planner) {
        sink.Log(step, kTrainGuideReward, iv.guide_reward / iv.env_steps, t);
        sink.Log(step, kTimePlannerUs, 1e6 * iv.planner_s / iv.env_steps, t);
        sink.Log(step, kTimePlannerWaitUs, 1e6 * iv.planner_wait_s / iv.env_steps, t);
      }
      sink.Log(step, kTimeEnvUs, 1e6 * iv.env_s / iv.env_steps, t);
      sink.Log(step, kTimeEvalS, eval_s, t);
      sink.Log(step, kTimeSps, iv.env_steps / std::max(1e-9, interval.Seconds()), t);
      interval.Restart();
      stats = TrainStats();
      iv = IntervalStats();
      result.last_eval = ev;
      if (config.on_eval) config.on_eval(step, ev, agent);
      status = scored ? fmt::format("eval return {:.1f} score {:.1f}", ev.mean_return, score)
                      : fmt::format("eval return {:.2f}", ev.mean_return);
      if (ckpt_every > 0 && step % ckpt_every == 0 && step < config.total_steps) {
        if (const char* bad = NonFiniteParams(agent, method.guide == sac::GuideMode::kCritic))
          diverged(bad, std::nan(""));
        save_checkpoint();
      }
    }
    bar.Update(step, status);
    if (stop) {
      drain_planner();
      save_checkpoint();
      bar.Finish();
      LogEvent(dir, fmt::format("interrupted step={} signal={}", step, StopSignals::Signal()));
      throw Interrupted(fmt::format(
          "stopped by signal {} at env step {}; its checkpoint is written and the same command "
          "resumes it ({})",
          StopSignals::Signal(), step, dir));
    }
  }
  drain_planner();
  if (const char* bad = NonFiniteParams(agent, method.guide == sac::GuideMode::kCritic))
    diverged(bad, std::nan(""));
  save_checkpoint();
  bar.Finish();
  LogEvent(dir, fmt::format("finish step={} wall_s={:.1f}", step, wall.Seconds()));
  result.env_steps = step;
  result.wall_s = wall.Seconds();
  return result;
}

}  // namespace afb::online
