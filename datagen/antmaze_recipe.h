// `afbench dataset make --task antmaze-*`: D4RL's antmaze recipe (facts.md §2.5, §3.6; D4RL
// scripts/generation/generate_ant_maze_datasets.py + relabel_antmaze_rewards.py) with afbench's
// goal reacher (the ant-goal policy, datasets/behavior/ant-goal/).
//
// num_envs antmaze envs run together. Every step each env's ant is steered by the waypoint
// driver (antmaze_waypoints.h) toward its episode target; the policy sees antmaze obs[2:29]
// plus the waypoint direction rescaled to norm 10 and is run once on the whole batch; its
// SAMPLED action (D4RL used rlkit's exploration policy) gets N(0, 0.2^2) noise and is clipped to
// [-1, 1] (D4RL's --noisy, which every D4RL antmaze file used). An episode times out when its
// step counter reaches max_episode_steps (D4RL: ts >= 1000, so episodes have 1001 steps); then
// the env is reset and a new target drawn. Finished episodes are stored in the order they end
// (step, then env index); the one crossing `size` is cut there with no end flag.
//
// Variants (TaskSpec::dataset), targets drawn from the data-generation maps (D4RL U_MAZE,
// BIG_MAZE, HARDEST_MAZE):
//   antmaze-umaze    fixed start ('R' cell), targets by D4RL's goal_sampler on the 'G' cell
//   antmaze-play     random free-cell starts, targets on the data map's 'G' cells
//   antmaze-diverse  random free-cell starts, targets on any open cell (random goals). facts.md
//                    marks UNCONFIRMED whether D4RL's files had random goals; we follow the
//                    D4RL and AF-Guide papers, and the files agree: D4RL issue #199 reports
//                    single isolated 1s per umaze-diverse trajectory, and TFDS counts 1,154
//                    terminal-split episodes there vs 10,154 for umaze (the ant passes through
//                    the eval goal on its way elsewhere instead of staying at it).
// Stored: observations (29 = qpos, qvel), actions (the executed, noised action), infos/goal (the
// episode target), infos/qpos, infos/qvel (the state of the observation; D4RL's script stored
// the post-step state, which `dataset validate` would flag as not replaying), timeouts.
// Rewards and terminals are relabelled as D4RL-v0 for the eval env's goal (one draw of the eval
// env's goal sampler): r[t] = terminals[t] = 1[||obs[t+1][:2] - goal|| <= 0.5], last entry 0.
#pragma once

#include <cstdint>
#include <string>

#include "core/progress.h"
#include "datasets/offline_dataset.h"
#include "datasets/tasks.h"

namespace afb::data {

struct AntMazeRecipe {
  TaskSpec task;     // an antmaze task: antmaze-umaze, antmaze-umaze-diverse, ...-{play,diverse}
  int64_t size = 0;  // transitions; 0 = D4RL's 1M
  uint64_t seed = 0;
  int num_envs = 64;           // envs stepped together (and the policy's batch)
  int threads = 1;             // env threads (0: all)
  std::string policy;          // goal reacher; "" = <DefaultBehaviorDir()>/ant-goal/reacher.policy
  bool noisy = true;           // N(0, 0.2^2) action noise (D4RL --noisy)
  bool deterministic = false;  // tanh(mean) instead of sampled actions
  int max_episode_steps = 1000;  // timeout when the step counter reaches it (1001-step episodes)
  // What the ant does once it reaches its target: kPassThrough (within reach_radius) draws its
  // next target on another open cell, so the ant passes through the goal region and keeps
  // moving, as D4RL's ant does; kOneTarget keeps the episode's one target (D4RL's script taken
  // literally: our reacher, more agile than D4RL's, then stays in the goal circle until the
  // timeout). reports/antmaze-datasets.md measures both.
  enum class AfterReach { kPassThrough, kOneTarget } after_reach = AfterReach::kPassThrough;
  double reach_radius = 1.0;  // pass-through: within this of its target, the ant gets a new one
  ProgressBar::Mode progress = ProgressBar::Mode::kAuto;
};

// What the generation saw (also stored in the dataset's metadata).
struct AntMazeStats {
  int64_t episodes = 0;              // stored episodes (the cut last one included)
  int64_t reached_target = 0;        // of them, the ant reached its first target (within the reach
                                     // radius; one target: within 0.5)
  int64_t targets_reached = 0;       // targets reached in all (pass-through: several per episode)
  int64_t episodes_with_reward = 0;  // of them, with a relabelled reward (eval goal visited)
  double mean_return = 0;            // relabelled reward per episode
  double std_return = 0;
  int64_t diverged = 0;  // env steps whose physics diverged (the env was reset)
  double seconds = 0;    // generation wall time
};

// True for the tasks this recipe makes (TaskSpec family "antmaze").
bool IsAntMazeTask(const std::string& task);

// The default goal-reacher policy path.
std::string DefaultAntGoalPolicy();

// Generates the dataset in memory (metadata records recipe, seed, policy, stats).
OfflineDataset MakeAntMazeDataset(const AntMazeRecipe& recipe, AntMazeStats* stats = nullptr);

}  // namespace afb::data
