#include "datagen/maze2d_recipe.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/rng.h"
#include "datagen/maze2d_controller.h"
#include "datasets/tasks.h"
#include "envs/env.h"
#include "envs/maze_layout.h"

namespace afb::data {

int64_t Maze2dDefaultSize(const std::string& task) {
  if (task == "maze2d-umaze") return 1000000;
  if (task == "maze2d-medium") return 2000000;
  if (task == "maze2d-large") return 4000000;
  Fail("'{}' is not a maze2d task (maze2d-umaze, maze2d-medium, maze2d-large)", task);
}

OfflineDataset MakeMaze2dDataset(const Maze2dRecipe& recipe) {
  const TaskSpec& task = recipe.task;
  AFB_CHECK(task.family == "maze2d", "'{}' is not a maze2d task", task.name);
  const int64_t size = recipe.size > 0 ? recipe.size : Maze2dDefaultSize(task.name);
  AFB_CHECK_GT(recipe.num_envs, 0, "--num-envs");
  const int n_env = static_cast<int>(std::min<int64_t>(recipe.num_envs, size));
  const std::string maze_size = task.env.substr(std::string("maze2d-").size());
  const envs::MazeLayout& layout = envs::Maze2dLayout(maze_size);

  // Envs run without a time limit: the ball is never reset mid-trajectory.
  envs::EnvOptions options;
  options.num_threads = recipe.threads;
  options.max_episode_steps = std::numeric_limits<int>::max();
  envs::BatchedEnv env(task.env, n_env, options);
  const int limit = envs::MakeEnvSpec(task.env).max_episode_steps;         // new target after this
  const Eigen::Vector2d task_goal = envs::Maze2dCellPoint(layout.goal());  // the env's goal

  OfflineDataset d;
  d.size = size;
  d.obs_dim = 4;
  d.act_dim = 2;
  d.nq = d.nv = d.goal_dim = 2;
  d.observations.resize(4 * size);
  d.actions.resize(2 * size);
  d.rewards.resize(size);
  d.terminals.assign(size, 0);
  d.timeouts.assign(size, 0);
  d.qpos.resize(2 * size);
  d.qvel.resize(2 * size);
  d.goals.resize(2 * size);

  // Env i fills transitions [begin[i], begin[i + 1]).
  std::vector<int64_t> begin(n_env + 1);
  for (int i = 0; i <= n_env; ++i) begin[i] = size * i / n_env;
  const int64_t steps = begin[1] - begin[0] + 1;  // longest segment (sizes differ by <= 1)

  std::vector<Maze2dWaypointController> controllers(n_env, Maze2dWaypointController(layout.grid()));
  std::vector<Rng> rngs;
  for (int i = 0; i < n_env; ++i)
    rngs.emplace_back(SeedFor(recipe.seed, fmt::format("maze2d/{}", i)));
  std::vector<Vec2> targets(n_env);
  std::vector<int> since_target(n_env, 0);
  const auto& cells = layout.open_cells();  // D4RL: empty and goal cells
  auto new_target = [&](int i) {
    const envs::Cell c = cells[rngs[i].UniformInt(cells.size())];
    targets[i] = {c.row + rngs[i].Uniform(-0.1, 0.1), c.col + rngs[i].Uniform(-0.1, 0.1)};
    since_target[i] = 0;
  };
  for (int i = 0; i < n_env; ++i) new_target(i);

  envs::StepBatch batch = env.MakeBatch();
  env.Reset(SeedFor(recipe.seed, "maze2d/envs"), &batch);
  Eigen::MatrixXf actions(2, n_env);
  ProgressBar bar(fmt::format("dataset {}", task.name), size, recipe.progress);
  int64_t written = 0;
  for (int64_t t = 0; t < steps; ++t) {
    // Record the state, act toward the waypoint, mark solved targets as timeouts.
    for (int i = 0; i < n_env; ++i) {
      const int64_t k = begin[i] + t;
      if (k >= begin[i + 1]) continue;
      const mjData* md = env.data(i);
      const float* o = batch.obs.col(i).data();
      bool solved = false;
      auto a = controllers[i].Act({o[0], o[1]}, {o[2], o[3]}, targets[i], rngs[i], &solved);
      for (int j = 0; j < 2; ++j) {
        if (recipe.noisy) a[j] += 0.5 * rngs[i].Normal();
        a[j] = std::clamp(a[j], -1.0, 1.0);
        actions(j, i) = static_cast<float>(a[j]);
        d.observations[4 * k + j] = o[j];
        d.observations[4 * k + 2 + j] = o[2 + j];
        d.actions[2 * k + j] = actions(j, i);
        d.qpos[2 * k + j] = static_cast<float>(md->qpos[j]);
        d.qvel[2 * k + j] = static_cast<float>(md->qvel[j]);
        d.goals[2 * k + j] = static_cast<float>(targets[i][j]);
      }
      const double dx = o[0] - task_goal[0], dy = o[1] - task_goal[1];
      d.rewards[k] = std::sqrt(dx * dx + dy * dy) <= 0.5 ? 1.0f : 0.0f;
      const bool done = solved || since_target[i] >= limit || k + 1 == begin[i + 1];
      d.timeouts[k] = done ? 1 : 0;
      ++since_target[i];
      if (done) new_target(i);
      ++written;
    }
    env.Step(actions, &batch);
    bar.Update(written);
  }
  bar.Finish();
  AFB_CHECK_EQ(written, size);

  d.metadata[kMetaRecipe] = std::string(fmt::format(
      "D4RL maze2d recipe: Q-iteration waypoints + PD control (p 10, d -1), random targets, "
      "continuous trajectories, sparse rewards relabelled for goal ({}, {}); {} parallel envs{}",
      task_goal[0], task_goal[1], n_env, recipe.noisy ? ", action noise N(0, 0.5^2)" : ""));
  d.metadata[kMetaSeed] = static_cast<int64_t>(recipe.seed);
  d.metadata[kMetaTask] = task.name;
  d.metadata["afbench/num_envs"] = static_cast<int64_t>(n_env);
  d.CheckConsistent();
  return d;
}

}  // namespace afb::data
