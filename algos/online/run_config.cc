#include "algos/online/run_config.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <type_traits>

#include "algos/nn/gemm.h"
#include "algos/online/methods.h"
#include "algos/online/run_folder.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/rng.h"
#include "envs/env_spec.h"

namespace afb::online {
namespace {

namespace fs = std::filesystem;

std::string Hex64(uint64_t h) { return fmt::format("{:016x}", h); }

}  // namespace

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
    const envs::EnvSpec spec = envs::MakeEnvSpec(task.env);
    const double bytes = double(capacity) * 4.0 * (2.0 * spec.obs_dim + spec.act_dim + 3.0);
    const double ram = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGE_SIZE));
    AFB_CHECK(
        ram <= 0 || bytes <= 0.8 * ram,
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
  if (!std::isnan(rtg_target)) {
    AFB_CHECK(m.planner == PlannerKind::kAfdt,
              "--rtg-target: method {} has no AFDT planner to condition on a return",
              m.report_name);
    AFB_CHECK(std::isfinite(rtg_target), "--rtg-target must be a finite number (got {})",
              rtg_target);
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
  j["format"] = kRunConfigFormat;
  j["task"] = task.name;
  j["env"] = task.env;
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
  j["capsule_inertia"] = capsule_inertia == envs::CapsuleInertia::kLegacy ? "legacy" : "exact";
  j["target_entropy"] = std::isnan(target_entropy) ? nlohmann::ordered_json()
                                                   : nlohmann::ordered_json(target_entropy);
  j["init"] = init;
  j["ref_min"] = task.ref_min;
  j["ref_max"] = task.ref_max;
  j["planner"] = PlannerName(m.planner);
  j["guide"] = sac::GuideModeName(m.guide);
  j["beta"] = EffectiveBeta();
  j["planner_updates"] = planner_updates;
  j["planner_checkpoint"] = planner_checkpoint;
  j["planner_seed"] = planner_seed;
  if (!std::isnan(rtg_target)) j["rtg_target"] = rtg_target;
  if (m.planner == PlannerKind::kTrajectory) {  // the search of the one method that has one
    nlohmann::ordered_json tt;
    for (const TtSearchField& f : kTtSearchFields) tt[f.key] = f.get(tt_search);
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

OnlineConfig OnlineConfig::FromJson(const std::string& text, const std::string& path) {
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    Fail("{}: not a run's config file (it does not parse as a JSON object)", path);
  // every key a config.json may hold; one this build does not know came from another version
  static const std::set<std::string> kKeys = {"format",
                                              "task",
                                              "env",
                                              "method",
                                              "seed",
                                              "total_steps",
                                              "num_envs",
                                              "learning_starts",
                                              "train_every",
                                              "eval_every",
                                              "eval_episodes",
                                              "checkpoint_every",
                                              "buffer_size",
                                              "batch_size",
                                              "capsule_inertia",
                                              "target_entropy",
                                              "init",
                                              "ref_min",
                                              "ref_max",
                                              "planner",
                                              "guide",
                                              "beta",
                                              "planner_updates",
                                              "planner_checkpoint",
                                              "planner_seed",
                                              "rtg_target",
                                              "tt_search",
                                              "data",
                                              "preset",
                                              "commit",
                                              "gemm",
                                              "afbench_version"};
  for (const auto& [key, value] : j.items())
    if (!kKeys.count(key))
      Fail(
          "{}: key '{}' is not one this afbench ({}) knows; the run was made by another "
          "version",
          path, key, AFB_VERSION);
  // format 1 (no "format" key): the files of builds before the key, which recorded
  // capsule_inertia, target_entropy and init only when not the default
  const int format =
      j.contains("format") && j["format"].is_number_integer() ? j["format"].get<int>() : 1;
  if (format < 1 || format > kRunConfigFormat)
    Fail(
        "{}: config format {} is not one this afbench ({}) reads (1 to {}); the run was made by "
        "another version",
        path, j["format"].dump(), AFB_VERSION, kRunConfigFormat);
  if (j.contains("target_entropy") && j["target_entropy"].is_null()) j.erase("target_entropy");
  const auto get = [&]<typename T>(const char* key, T fallback, bool required) -> T {
    if (!j.contains(key)) {
      if (required) Fail("{}: no '{}'; not a run's config file", path, key);
      return fallback;
    }
    try {
      return j[key].get<T>();
    } catch (const std::exception&) {
      Fail("{}: '{}' is {}, not a {}", path, key, j[key].dump(),
           std::is_same_v<T, std::string> ? "string" : "number");
    }
  };
  OnlineConfig c;
  const std::string task = get.operator()<std::string>("task", "", true);
  const std::string env = get.operator()<std::string>("env", "", true);
  bool registered = false;
  for (const TaskSpec& t : AllTasks()) registered = registered || t.name == task;
  c.task = registered ? FindTask(task) : EnvTask(env);
  if (c.task.name != task || c.task.env != env)
    Fail("{}: task '{}' on env '{}' is not a task or env of this build", path, task, env);
  c.method = get.operator()<std::string>("method", "", true);
  const MethodSpec& m = FindMethod(c.method);  // an unknown one: one line naming the methods
  c.seed = get.operator()<int>("seed", 0, true);
  c.total_steps = get.operator()<int64_t>("total_steps", 0, true);
  c.num_envs = get.operator()<int>("num_envs", 0, true);
  c.learning_starts = get.operator()<int64_t>("learning_starts", 0, true);
  c.train_every = get.operator()<int>("train_every", 0, true);
  c.eval_every = get.operator()<int64_t>("eval_every", 0, true);
  c.eval_episodes = get.operator()<int>("eval_episodes", 0, true);
  c.checkpoint_every = get.operator()<int64_t>("checkpoint_every", 0, true);
  c.buffer_size = get.operator()<int64_t>("buffer_size", 0, true);
  c.batch_size = get.operator()<int>("batch_size", 0, true);
  // always recorded since format 2; format 1 recorded them only when not the default
  const std::string inertia = get.operator()<std::string>("capsule_inertia", "exact", false);
  if (inertia != "exact" && inertia != "legacy")
    Fail("{}: capsule_inertia '{}' is neither exact nor legacy", path, inertia);
  c.capsule_inertia =
      inertia == "legacy" ? envs::CapsuleInertia::kLegacy : envs::CapsuleInertia::kExact;
  c.target_entropy = get.operator()<double>("target_entropy", c.target_entropy, false);
  c.init = get.operator()<std::string>("init", "torch", false);
  const double beta = get.operator()<double>("beta", m.beta, true);
  c.beta = beta == m.beta ? std::numeric_limits<double>::quiet_NaN() : beta;
  c.planner_updates = get.operator()<int64_t>("planner_updates", 0, true);
  c.planner_checkpoint = get.operator()<int64_t>("planner_checkpoint", 0, true);
  c.planner_seed = get.operator()<uint64_t>("planner_seed", 0, true);
  c.rtg_target = get.operator()<double>("rtg_target", c.rtg_target, false);
  if (m.planner == PlannerKind::kTrajectory) {
    if (!j.contains("tt_search") || !j["tt_search"].is_object())
      Fail(
          "{}: an AF-Guide[TT] run from before its search settings were recorded (it searched "
          "with beam 32 x 2, horizon 5 and sampling seed 0); pass --overwrite to start it again",
          path);
    for (const TtSearchField& f : kTtSearchFields) {
      if (!j["tt_search"].contains(f.key) || !j["tt_search"][f.key].is_number_integer())
        Fail("{}: tt_search has no whole number '{}'", path, f.key);
      try {
        f.set(c.tt_search, j["tt_search"][f.key].get<int>());
      } catch (const Error& e) {
        Fail("{}: tt_search: {}", path, e.what());
      }
    }
  }
  c.preset = get.operator()<std::string>("preset", "", false);
  c.commit = get.operator()<std::string>("commit", "", false);
  c.gemm = get.operator()<std::string>("gemm", "eigen", false);  // older files ran on Eigen
  // what the file records of the task and method must be what this build derives from them
  nlohmann::ordered_json derived = nlohmann::ordered_json::parse(c.ToJson());
  for (const char* key : {"ref_min", "ref_max", "planner", "guide"})
    if (j.contains(key) && j[key] != derived[key])
      Fail("{}: {} is {}, but this build's {} has {}", path, key, j[key].dump(),
           key[0] == 'r' ? c.task.name : c.method, derived[key].dump());
  return c;
}

std::string OnlineConfig::Identity() const {
  OnlineConfig c = *this;
  c.commit.clear();  // a resumed run keeps its start's commit; the resuming one is logged
  c.gemm = "-";      // a folder's own kernel is used (RunGemm)
  c.run_dir.clear();
  c.overwrite = false;
  return c.ToJson();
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

nn::GemmBackend OnlineConfig::RunGemmBackend() const {
  const std::string name = RunGemm();
  nn::GemmBackend gemm;
  if (!nn::ParseGemmBackend(name, &gemm) || !nn::GemmBackendAvailable(gemm))
    Fail("run {}: matrix kernel '{}' is not available in this build (it has: {})", run_dir, name,
         nn::GemmBackendsAvailable());
  return gemm;
}

sac::SacConfig OnlineConfig::AgentConfig(const envs::EnvSpec& spec) const {
  const MethodSpec& m = FindMethod(method);
  sac::SacConfig sc;
  sc.obs_dim = spec.obs_dim;
  sc.act_dim = spec.act_dim;
  sc.batch_size = batch_size;
  sc.buffer_size = buffer_size > 0 ? buffer_size : total_steps;
  sc.guide = m.guide;
  sc.beta = EffectiveBeta();
  if (!std::isnan(target_entropy)) sc.target_entropy = target_entropy;
  sc.init = init;
  sc.num_threads = threads;
  sc.seed = SeedFor(seed, "sac");
  return sc;
}

envs::EnvOptions OnlineConfig::TrainEnvOptions() const {
  envs::EnvOptions o;
  o.num_threads = threads;
  o.capsule_inertia = capsule_inertia;
  return o;
}

int64_t OnlineConfig::CheckpointEvery() const {
  return checkpoint_every == 0 ? 0 : (checkpoint_every + eval_every - 1) / eval_every * eval_every;
}

std::string OnlineConfig::StartEvent() const {
  const MethodSpec& m = FindMethod(method);
  return fmt::format("start method={} seed={} steps={} beta={}{} commit={}{}", m.report_name, seed,
                     total_steps, EffectiveBeta(),
                     m.planner == PlannerKind::kTrajectory
                         ? fmt::format(" tt_search=\"{}\"", tt_search.Describe())
                         : std::string(),
                     commit, MachineField());
}

bool SameRun(const OnlineConfig& a, const OnlineConfig& b) { return a.Identity() == b.Identity(); }

int64_t ExtensionOf(const OnlineConfig& old, const OnlineConfig& config) {
  if (old.total_steps >= config.total_steps) return 0;
  OnlineConfig longer = old;
  longer.total_steps = config.total_steps;
  if (!SameRun(longer, config)) return 0;
  AFB_CHECK(config.buffer_size > 0,
            "run folder {}: its replay capacity is its --steps ({}, buffer_size 0), so it cannot "
            "be extended to {} steps with the same numbers; start a new run with --buffer-size",
            config.run_dir, old.total_steps, config.total_steps);
  return old.total_steps;
}

void CheckSameData(const std::string& old_json, const RunData& now, const std::string& dir) {
  const nlohmann::json old = nlohmann::json::parse(old_json, nullptr, false);
  if (old.is_discarded()) return;  // not a config file: OnlineConfig::FromJson reports it
  if (!old.contains("data") || !old["data"].is_object())
    Fail(
        "run folder {} does not record the dataset and planner it trained on; pass --overwrite "
        "to start it again (config.json)",
        dir);
  const nlohmann::json& d = old["data"];
  const auto text = [&](const char* k) { return d.value(k, std::string("?")); };
  const bool same_data = text("dataset_hash") == Hex64(now.dataset_hash);
  const bool same_planner =
      text("planner_key") == Hex64(now.planner_key) &&
      text("planner_file_hash") == Hex64(now.planner_file_hash) &&
      d.value("planner_checkpoint_update", int64_t{-1}) == now.planner_checkpoint_update;
  if (same_data && same_planner) return;
  Fail(
      "run folder {} trained on dataset {} {} with planner key {} file {} (update {}), but the "
      "cache now gives {}; resuming would mix two runs (--overwrite starts it again) "
      "(config.json)",
      dir, text("dataset_file"), text("dataset_hash"), text("planner_key"),
      text("planner_file_hash"), d.value("planner_checkpoint_update", int64_t{-1}), now.ToText());
}

std::unique_ptr<RunLock> OpenRunFolder(const OnlineConfig& config, const std::string& config_json,
                                       const RunData* data) {
  const std::string& dir = config.run_dir;
  if (config.overwrite) {
    std::error_code ec;
    if (fs::exists(dir, ec) && !fs::is_empty(dir, ec) && !IsRunFolder(dir)) ClearRunFolder(dir);
  }
  MakeDirs(dir);
  auto lock = std::make_unique<RunLock>(dir);
  if (config.overwrite) {
    ClearRunFolder(dir);
  } else if (const std::optional<RunFailure> f = ReadFailure(dir)) {
    Fail("run folder {} {} at env step {} ({} {}); --overwrite starts it again ({}/failed.json)",
         dir, f->reason, f->step, f->quantity, f->value, dir);
  }
  MakeDirs(dir + "/checkpoint");
  if (fs::exists(dir + "/config.json")) {
    const std::string old_json = ReadFile(dir + "/config.json");
    OnlineConfig old;
    try {
      old = OnlineConfig::FromJson(old_json, dir + "/config.json");
    } catch (const Error& e) {
      Fail("run folder {}: {}; pass --overwrite to replace it or choose another --run-dir", dir,
           e.what());
    }
    // A folder whose config.json its parent wrote (`run`, `sweep`) and that has not trained yet
    // learns its data now; one that has trained must go on with the data it started with.
    const bool records_data = nlohmann::json::parse(old_json, nullptr, false).contains("data");
    const bool trained =
        fs::exists(dir + "/checkpoint/LATEST") || fs::exists(dir + "/progress.csv");
    if (data != nullptr && (records_data || trained)) CheckSameData(old_json, *data, dir);
    const int64_t extend_from = ExtensionOf(old, config);
    if (extend_from > 0) {
      AFB_CHECK(config.extend,
                "run folder {} holds a run of {} env steps; pass --extend to continue it to {} "
                "(or --overwrite to replace it)",
                dir, extend_from, config.total_steps);
      WriteFileAtomic(dir + "/config.json", config_json);
      LogEvent(dir, fmt::format("extend total_steps={}->{} commit={}{}", extend_from,
                                config.total_steps, config.commit, MachineField()));
    } else if (!SameRun(old, config)) {
      Fail(
          "run folder {} holds a run with a different config; pass --overwrite to replace it "
          "or choose another --run-dir",
          dir);
    } else if (data != nullptr && !records_data) {
      WriteFileAtomic(dir + "/config.json", config_json);
    }
  } else {
    WriteFileAtomic(dir + "/config.json", config_json);
  }
  return lock;
}

}  // namespace afb::online
