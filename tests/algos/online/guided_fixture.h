// Shared by the guided-loop tests: a private dataset and planner cache per test process with tiny
// planners made on demand, a short run config, and metric readers.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "algos/online/methods.h"
#include "algos/online/online_loop.h"
#include "algos/planners/planner_cache.h"
#include "core/rng.h"
#include "datagen/maze2d_recipe.h"
#include "datasets/offline_dataset.h"
#include "datasets/random_walk.h"
#include "datasets/tasks.h"
#include "envs/env_spec.h"
#include "reports/metric_sink.h"

namespace afb::online::testing {

namespace fs = std::filesystem;
using Rows = std::vector<std::tuple<int64_t, std::string, double>>;

// A private dataset and planner cache for this test process, with tiny planners made on demand.
class Cache {
 public:
  static Cache& Get() {
    static Cache c;
    return c;
  }
  // Makes the task's tiny dataset and pretrains the (task, kind) planner once per process.
  void Ensure(const std::string& task_name, const std::string& kind) {
    const std::string key = task_name + "/" + kind;
    if (made_.count(key)) return;
    const TaskSpec& task = FindTask(task_name);
    const std::string file = (root_ / "data" / task.d4rl_file).string();
    if (!fs::exists(file)) data::WriteDataset(file, MakeData(task));
    const data::ActionFreeView view = data::ReadActionFreeView(file);
    if (kind == "tt") {
      planners::TtPretrainConfig pc = planners::DefaultTtPretrainConfig(task);
      pc.updates = kPlannerUpdates;
      planners::TtPretrainToCache(task, view, pc);
    } else {
      planners::PretrainConfig pc =
          planners::DefaultPretrainConfig(task, /*use_rtg=*/kind == "afdt");
      pc.updates = kPlannerUpdates;
      planners::PretrainToCache(task, kind, view, pc);
    }
    made_.insert(key);
  }
  // A tiny AFTT planner (1 layer x 16 wide, 10 bins, a kTinyTtWindow-transition window, 3
  // updates) stored in the cache slot of the default AFTT planner pretrained for
  // kTinyTtUpdates updates: the online loop's LoadCachedPlanner("tt") finds it (the slot is
  // named by the config asked for, the file holds its own model) and a beam search costs
  // microseconds. Runs use planner_updates = kTinyTtUpdates.
  void EnsureTinyTt(const std::string& task_name) {
    const std::string key = task_name + "/tiny-tt";
    if (made_.count(key)) return;
    const TaskSpec& task = FindTask(task_name);
    const std::string file = (root_ / "data" / task.d4rl_file).string();
    if (!fs::exists(file)) data::WriteDataset(file, MakeData(task));
    const data::ActionFreeView view = data::ReadActionFreeView(file);
    planners::TtPretrainConfig tiny;
    tiny.model.bins = 10;
    tiny.model.hidden = 16;
    tiny.model.layers = 1;
    tiny.model.heads = 2;
    tiny.model.dropout = 0.0;
    tiny.model.context_len = kTinyTtWindow;
    tiny.batch_size = 8;
    tiny.updates = 3;
    tiny.checkpoints = {3};
    tiny.valid_batches = 1;
    const planners::PlannerFile f = planners::TtPretrainToCache(task, view, tiny);
    planners::TtPretrainConfig slot = planners::DefaultTtPretrainConfig(task);
    slot.updates = kTinyTtUpdates;
    slot.model.state_dim = view.obs_dim();
    planners::SavePlannerFile(
        planners::PlannerCachePath(task.name, "tt",
                                   planners::TtPlannerKey(view.content_hash(), slot)),
        f);
    made_.insert(key);
  }
  static constexpr int64_t kPlannerUpdates = 6;
  static constexpr int64_t kTinyTtUpdates = 7;
  static constexpr int kTinyTtWindow = 6;
  std::string Dir(const std::string& name) const {
    const fs::path p = root_ / "runs" / name;
    fs::remove_all(p);
    return p.string();
  }

 private:
  Cache() {
    root_ = fs::temp_directory_path() / ("afb_guided_test_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_ / "data");
    setenv("AFBENCH_DATA", (root_ / "data").c_str(), 1);
    setenv("D4RL_DATASET_DIR", (root_ / "data").c_str(), 1);
    setenv("AFBENCH_CACHE", (root_ / "cache").c_str(), 1);
  }
  ~Cache() { fs::remove_all(root_); }

  // maze2d: the real recipe, 3000 transitions. Locomotion: a smooth random walk in the env's
  // observation size with 50-step trajectories (the planner only has to exist and be finite).
  static data::OfflineDataset MakeData(const TaskSpec& task) {
    if (task.family == "maze2d") {
      data::Maze2dRecipe r;
      r.task = task;
      r.size = 3000;
      r.num_envs = 4;
      r.progress = ProgressBar::Mode::kNever;
      return data::MakeMaze2dDataset(r);
    }
    data::OfflineDataset d = data::RandomWalkDataset(envs::MakeEnvSpec(task.env).obs_dim, 20, 50,
                                                     /*seed=*/11, /*reward_max=*/3.0);
    d.metadata[data::kMetaRecipe] = std::string("guided_test random walk");
    d.metadata[data::kMetaSeed] = int64_t{11};
    return d;
  }

  fs::path root_;
  std::set<std::string> made_;
};

// A short but complete run on a task: random steps, updates, evaluations, checkpoints.
inline OnlineConfig SmallRun(const std::string& task_name, const std::string& method,
                             const std::string& dir) {
  const TaskSpec& t = FindTask(task_name);
  OnlineConfig c;
  c.task = t;
  c.method = method;
  c.seed = 3;
  c.total_steps = 600;
  c.learning_starts = 100;
  c.train_every = 5;
  c.eval_every = 200;
  c.eval_episodes = 2;
  c.checkpoint_every = 200;
  c.batch_size = 32;
  c.planner_updates = Cache::kPlannerUpdates;
  c.run_dir = dir;
  c.progress = ProgressBar::Mode::kNever;
  const MethodSpec& m = FindMethod(method);
  if (m.planner != PlannerKind::kNone) Cache::Get().Ensure(t.name, PlannerName(m.planner));
  return c;
}

// Metric values without wall-clock rows; `drop` names metric prefixes to leave out.
inline Rows Values(const std::string& dir, const std::vector<std::string>& drop = {}) {
  Rows v;
  for (const auto& r : reports::ReadMetrics(dir + "/progress.csv")) {
    bool skip = r.metric.rfind("time/", 0) == 0;
    for (const std::string& p : drop) skip = skip || r.metric.rfind(p, 0) == 0;
    if (!skip) v.emplace_back(r.env_step, r.metric, r.value);
  }
  return v;
}

inline std::set<std::string> MetricNames(const std::string& dir) {
  std::set<std::string> s;
  for (const auto& r : reports::ReadMetrics(dir + "/progress.csv")) s.insert(r.metric);
  return s;
}

// Every method end to end: 400 steps on 2 envs, two evaluations; the fixed metric names are
// there (and only where they apply), values are finite, mazes get trajectories.csv.
inline void ExpectSmokeRun(const std::string& task, const std::string& method) {
  const MethodSpec& m = FindMethod(method);
  const std::string dir = Cache::Get().Dir("smoke");
  OnlineConfig c = SmallRun(task, method, dir);
  c.num_envs = 2;
  c.total_steps = 400;
  c.eval_every = 200;
  RunOnline(c);
  const std::set<std::string> names = MetricNames(dir);
  for (const char* n :
       {kEvalReturn, kEvalReturnStd, kEvalLength, kEvalScore, kTrainCriticLoss, kTrainActorLoss,
        kTrainAlpha, kTrainQMean, kTimeSps, kTimeUpdateMs, kTimeEnvUs, kTimeEvalS})
    EXPECT_TRUE(names.count(n)) << n;
  const bool maze = FindTask(task).family != "locomotion";
  EXPECT_EQ(names.count(kEvalSuccess), maze ? 1u : 0u);
  const bool planned = m.planner != PlannerKind::kNone;
  EXPECT_EQ(names.count(kTrainGuideReward), planned ? 1u : 0u);
  EXPECT_EQ(names.count(kTimePlannerUs), planned ? 1u : 0u);
  EXPECT_EQ(names.count(kTrainGuideLoss), m.guide == sac::GuideMode::kCritic ? 1u : 0u);
  for (const auto& r : reports::ReadMetrics(dir + "/progress.csv")) {
    EXPECT_TRUE(std::isfinite(r.value)) << r.metric;
    EXPECT_EQ(r.method, m.report_name);
    if (r.metric == kTrainGuideReward) EXPECT_LT(r.value, 0.0);
  }
  EXPECT_EQ(fs::exists(dir + "/trajectories.csv"), maze);
}

}  // namespace afb::online::testing
