#include "datagen/antmaze_recipe.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/rng.h"
#include "core/timer.h"
#include "datagen/antmaze_waypoints.h"
#include "datagen/locomotion_recipe.h"
#include "datagen/policy_rollout.h"
#include "datasets/tasks.h"
#include "envs/env.h"
#include "envs/maze_layout.h"

namespace afb::data {
namespace {

constexpr int kObs = 29, kAct = 8, kNq = 15, kNv = 14;

// One env's episode in progress (columns = steps).
struct Episode {
  std::vector<float> obs, act, qpos, qvel, goal;
  bool reached = false;
  void Clear() {
    for (auto* v : {&obs, &act, &qpos, &qvel, &goal}) v->clear();
    reached = false;
  }
  int64_t length() const { return static_cast<int64_t>(act.size() / kAct); }
};

}  // namespace

bool IsAntMazeTask(const std::string& task) {
  for (const TaskSpec& t : AllTasks())
    if ((t.name == task || t.d4rl_id == task) && t.family == "antmaze") return true;
  return false;
}

std::string DefaultAntGoalPolicy() { return DefaultBehaviorDir() + "/ant-goal/reacher.policy"; }

OfflineDataset MakeAntMazeDataset(const AntMazeRecipe& recipe, AntMazeStats* stats_out) {
  Stopwatch watch;
  const TaskSpec& task = recipe.task;
  AFB_CHECK(task.family == "antmaze", "'{}' is not an antmaze task", task.name);
  const int64_t size = recipe.size > 0 ? recipe.size : 1000000;
  AFB_CHECK_GT(recipe.num_envs, 0, "--num-envs");
  AFB_CHECK_GT(recipe.max_episode_steps, 0, "max_episode_steps");
  const int n_env = recipe.num_envs;
  const std::string maze = task.env.substr(std::string("antmaze-").size());
  const envs::MazeLayout& layout = envs::AntMazeDataLayout(maze);
  const AntMazeWaypointDriver driver(layout);

  // the variant: where episodes start and where their targets are drawn
  const bool fixed_start = task.dataset == "antmaze-umaze";
  const bool random_goals = task.dataset == "antmaze-diverse";
  AFB_CHECK(fixed_start || random_goals || task.dataset == "antmaze-play",
            "{}: unknown antmaze recipe '{}'", task.name, task.dataset);
  const std::vector<envs::Cell>& goal_cells =
      random_goals ? layout.open_cells() : layout.goal_cells();
  const bool pass_through = recipe.after_reach == AntMazeRecipe::AfterReach::kPassThrough;

  // the goal the rewards are relabelled for: the eval env's (D4RL: gym.make(...).target_goal)
  Eigen::Vector2d eval_goal;
  {
    envs::BatchedEnv eval_env(task.env, 1);
    envs::StepBatch b = eval_env.MakeBatch();
    eval_env.Reset(SeedFor(recipe.seed, "antmaze/eval_goal"), &b);
    eval_goal = {eval_env.goal(0)[0], eval_env.goal(0)[1]};
  }

  // the envs: no early end at the goal, 1001-step episodes, D4RL's start rule
  envs::EnvOptions options;
  options.num_threads = recipe.threads;
  options.terminate_at_goal = false;
  options.max_episode_steps = recipe.max_episode_steps + 1;
  options.ant_start = fixed_start ? envs::AntStart::kFixed : envs::AntStart::kRandomFreeCell;
  envs::BatchedEnv env(task.env, n_env, options);

  const std::string policy_path = recipe.policy.empty() ? DefaultAntGoalPolicy() : recipe.policy;
  BehaviorPolicy policy("ant-goal", policy_path);
  const nlohmann::json policy_info = ReadPolicySidecar(policy_path);

  OfflineDataset d;
  d.size = size;
  d.obs_dim = kObs;
  d.act_dim = kAct;
  d.nq = kNq;
  d.nv = kNv;
  d.goal_dim = 2;
  d.observations.resize(kObs * size);
  d.actions.resize(kAct * size);
  d.terminals.assign(size, 0);
  d.timeouts.assign(size, 0);
  d.qpos.resize(kNq * size);
  d.qvel.resize(kNv * size);
  d.goals.resize(2 * size);

  // per-env streams: targets, waypoint noise and action noise; one for the policy's samples
  std::vector<Rng> rngs;
  for (int i = 0; i < n_env; ++i)
    rngs.emplace_back(SeedFor(recipe.seed, fmt::format("antmaze/{}", i)));
  Rng policy_rng(SeedFor(recipe.seed, "antmaze/policy"));
  std::vector<Eigen::Vector2d> targets(n_env);
  // after a reach: a target on any open cell but the reached target's own
  std::vector<envs::Cell> next_cells;
  auto new_target = [&](int i, bool first) {
    if (first) {
      targets[i] = SampleAntMazeGoal(layout, goal_cells, rngs[i]);
    } else {
      const envs::Cell here = envs::AntMazeCellAt(layout, targets[i]);
      next_cells.clear();
      for (const envs::Cell& c : layout.open_cells())
        if (!(c == here)) next_cells.push_back(c);
      targets[i] = SampleAntMazeGoal(layout, next_cells, rngs[i]);
    }
    env.SetGoal(i, targets[i].x(), targets[i].y());
  };

  envs::StepBatch batch = env.MakeBatch();
  env.Reset(SeedFor(recipe.seed, "antmaze/envs"), &batch);
  for (int i = 0; i < n_env; ++i) new_target(i, true);
  Eigen::MatrixXf policy_obs(kObs, n_env), actions(kAct, n_env);
  std::vector<Episode> episodes(n_env);
  AntMazeStats stats;
  int64_t written = 0;

  // Append a finished episode; the one crossing `size` is cut there and gets no end flag.
  auto store = [&](Episode& e) {
    const int64_t n = std::min(e.length(), size - written);
    std::copy_n(e.obs.data(), kObs * n, d.observations.data() + kObs * written);
    std::copy_n(e.act.data(), kAct * n, d.actions.data() + kAct * written);
    std::copy_n(e.qpos.data(), kNq * n, d.qpos.data() + kNq * written);
    std::copy_n(e.qvel.data(), kNv * n, d.qvel.data() + kNv * written);
    std::copy_n(e.goal.data(), 2 * n, d.goals.data() + 2 * written);
    if (n == e.length()) d.timeouts[written + n - 1] = 1;
    written += n;
    ++stats.episodes;
    stats.reached_target += e.reached ? 1 : 0;
    e.Clear();
  };

  ProgressBar bar(fmt::format("dataset {}", task.name), size, recipe.progress);
  while (written < size) {
    // waypoint directions -> the goal reacher's input: antmaze obs[2:29] + direction (norm 10)
    for (int i = 0; i < n_env; ++i) {
      const float* o = batch.obs.col(i).data();
      const Eigen::Vector2d xy(o[0], o[1]);
      const Eigen::Vector2d dir = GoalDirection(xy, driver.Waypoint(xy, targets[i], rngs[i]));
      std::copy_n(o + 2, kObs - 2, policy_obs.col(i).data());
      policy_obs(kObs - 2, i) = static_cast<float>(dir.x());
      policy_obs(kObs - 1, i) = static_cast<float>(dir.y());
    }
    policy.Act(policy_obs, recipe.deterministic, policy_rng, actions);

    // noise, clip, record the row of each env's episode
    for (int i = 0; i < n_env; ++i) {
      Episode& e = episodes[i];
      for (int j = 0; j < kAct; ++j) {
        float a = actions(j, i);
        if (recipe.noisy) a += static_cast<float>(0.2 * rngs[i].Normal());
        actions(j, i) = std::clamp(a, -1.0f, 1.0f);
      }
      const mjData* md = env.data(i);
      e.obs.insert(e.obs.end(), batch.obs.col(i).data(), batch.obs.col(i).data() + kObs);
      e.act.insert(e.act.end(), actions.col(i).data(), actions.col(i).data() + kAct);
      for (int j = 0; j < kNq; ++j) e.qpos.push_back(static_cast<float>(md->qpos[j]));
      for (int j = 0; j < kNv; ++j) e.qvel.push_back(static_cast<float>(md->qvel[j]));
      e.goal.push_back(static_cast<float>(targets[i].x()));
      e.goal.push_back(static_cast<float>(targets[i].y()));
    }
    const Eigen::VectorXi diverged_before = batch.diverged;
    env.Step(actions, &batch);

    // success against the episode's own target; finished episodes are stored in env order
    for (int i = 0; i < n_env && written < size; ++i) {
      Episode& e = episodes[i];
      const float* fo = batch.final_obs.col(i).data();
      // reached: within the reach radius (pass-through) or D4RL's 0.5 (one target)
      const double radius = pass_through ? recipe.reach_radius : 0.5;
      const bool at_target = (Eigen::Vector2d(fo[0], fo[1]) - targets[i]).norm() <= radius;
      stats.diverged += batch.diverged(i) - diverged_before(i);
      const bool counts = at_target && (pass_through || !e.reached);
      stats.targets_reached += counts ? 1 : 0;
      e.reached = e.reached || at_target;
      if (batch.terminated(i) || batch.truncated(i)) {
        store(e);
        new_target(i, true);
      } else if (pass_through && at_target) {
        new_target(i, false);
      }
    }
    bar.Update(written);
  }
  bar.Finish();
  AFB_CHECK_EQ(written, size);

  // D4RL-v0 relabelling for the eval goal, then the episode statistics (episodes end at
  // timeouts; the cut last one counts too)
  RelabelAntMazeRewards(d.observations, kObs, size, eval_goal, &d.rewards, &d.terminals);
  {
    std::vector<double> returns;
    double ret = 0;
    bool any = false;
    for (int64_t t = 0; t < size; ++t) {
      ret += d.rewards[t];
      any = any || d.rewards[t] > 0;
      if (d.timeouts[t] || t + 1 == size) {
        returns.push_back(ret);
        stats.episodes_with_reward += any ? 1 : 0;
        ret = 0;
        any = false;
      }
    }
    double sum = 0, sq = 0;
    for (double r : returns) sum += r;
    stats.mean_return = sum / returns.size();
    for (double r : returns) sq += (r - stats.mean_return) * (r - stats.mean_return);
    stats.std_return = std::sqrt(sq / returns.size());
  }
  stats.seconds = watch.Seconds();

  d.metadata[kMetaRecipe] = std::string(fmt::format(
      "D4RL antmaze recipe: goal reacher {} ({} actions{}) steered by BFS cell waypoints "
      "(U(0,1) noise, direction rescaled to norm 10), {} starts, first target on {} of the data "
      "map, {}, {}-step episodes, D4RL-v0 sparse relabelling for eval goal ({:.4f}, {:.4f}); {} "
      "parallel envs",
      policy_path, recipe.deterministic ? "deterministic" : "sampled",
      recipe.noisy ? " + N(0, 0.2^2) noise" : "", fixed_start ? "fixed" : "random free-cell",
      random_goals ? "any open cell" : "the 'G' cells",
      pass_through ? "a new target on any open cell whenever the ant is within 0.5 of its target"
                   : "one target per episode",
      recipe.max_episode_steps + 1, eval_goal.x(), eval_goal.y(), n_env));
  d.metadata[kMetaSeed] = static_cast<int64_t>(recipe.seed);
  d.metadata[kMetaTask] = task.name;
  d.metadata["afbench/num_envs"] = static_cast<int64_t>(n_env);
  d.metadata["afbench/eval_goal_x"] = eval_goal.x();
  d.metadata["afbench/eval_goal_y"] = eval_goal.y();
  d.metadata["afbench/policy"] = policy_path;
  d.metadata["afbench/policy_hash"] = HashToHex(HashString(ReadFile(policy_path)));
  for (const char* key : {"git_commit", "env_steps"})
    if (policy_info.contains(key))
      d.metadata[fmt::format("afbench/policy_{}", key)] = policy_info[key].dump();
  d.metadata["afbench/episodes"] = stats.episodes;
  d.metadata["afbench/reached_target"] = stats.reached_target;
  d.metadata["afbench/targets_reached"] = stats.targets_reached;
  d.metadata["afbench/after_reach"] = std::string(pass_through ? "pass-through" : "one-target");
  d.metadata["afbench/episodes_with_reward"] = stats.episodes_with_reward;
  d.metadata["afbench/diverged_steps"] = stats.diverged;
  d.CheckConsistent();
  if (stats_out) *stats_out = stats;
  return d;
}

}  // namespace afb::data
