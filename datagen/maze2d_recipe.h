// `afbench dataset make --task maze2d-*`: D4RL's maze2d recipe (facts.md §2.5).
//
// Each of num_envs point-mass envs runs one continuous trajectory: a random navigation target
// (a free or goal cell point + U(-0.1, 0.1)), a Q-iteration path on the grid, noisy waypoints,
// PD control; when the target is solved (or after the env's episode limit) a new target is
// drawn and the ball keeps going, never reset. Those moments are the timeouts; terminals are
// all 0. Rewards are relabelled for the task's fixed goal from the current observation, as
// D4RL's files are: r[t] = 1[||obs[t][:2] - goal|| <= 0.5]. The envs' segments are stored one
// after another, the last step of each marked as a timeout.
#pragma once

#include <cstdint>
#include <string>

#include "core/progress.h"
#include "datasets/offline_dataset.h"
#include "datasets/tasks.h"

namespace afb::data {

struct Maze2dRecipe {
  TaskSpec task;     // a maze2d task: maze2d-umaze, maze2d-medium, maze2d-large
  int64_t size = 0;  // transitions; 0 = D4RL's size (1M, 2M, 4M)
  uint64_t seed = 0;
  int num_envs = 64;   // parallel trajectories
  bool noisy = false;  // D4RL's --noisy: N(0, 0.5^2) added to actions before clipping
  int threads = 1;     // env threads (0: all); maze2d physics is too cheap to split (bench)
  ProgressBar::Mode progress = ProgressBar::Mode::kAuto;
};

// D4RL's dataset size for a maze2d task.
int64_t Maze2dDefaultSize(const std::string& task);

// Generates the dataset in memory (metadata records recipe, seed, sizes).
OfflineDataset MakeMaze2dDataset(const Maze2dRecipe& recipe);

}  // namespace afb::data
