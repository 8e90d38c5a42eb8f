// ActionFreeView: what planners get from a dataset. States, rewards, terminals, timeouts,
// trajectory boundaries, returns-to-go and normalisation statistics; never actions.
//
// The view holds no actions and no reference to the OfflineDataset it came from, and has no
// friends, so planner code that takes a view cannot read an action by accident.
//
// Trajectories follow D4RL's split rule (d4rl sequence_dataset; AFG download_datasets_afdt.py):
// walk transitions in order, close a trajectory at terminals[i] OR timeouts[i]; a trailing tail
// that never ends is DROPPED. Every array of the view covers only the kept transitions, which
// are always a prefix [0, size()) of the file.
//
// Statistics follow AFG's D4RLTrajectoryDataset (facts.md §1.3):
//   state mean/std: over all kept transitions, population std + 1e-6;
//   delta mean/std: over s[t+1] - s[t] inside each trajectory (never across a boundary),
//   population std + 1e-6. (A dataset with no deltas at all gets mean 0, std 1.)
//   returns-to-go: undiscounted reverse cumulative sum of rewards inside each trajectory,
//   unscaled (divide by the task's rtg_scale where AFDT needs it).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "datasets/offline_dataset.h"

namespace afb::data {

struct Trajectory {
  int64_t start = 0;          // index of its first transition
  int64_t length = 0;         // number of transitions
  bool terminated = false;    // ended on a terminal (else on a timeout)
  double episode_return = 0;  // sum of its rewards
};

// D4RL's split rule over flags of N transitions; `kept` gets the number of transitions that
// belong to a trajectory (the dropped tail is N - kept).
std::vector<Trajectory> FindTrajectories(std::span<const uint8_t> terminals,
                                         std::span<const uint8_t> timeouts,
                                         std::span<const float> rewards, int64_t* kept);

class ActionFreeView {
 public:
  // Copies states, rewards and flags out of `data` (which needs observations).
  explicit ActionFreeView(const OfflineDataset& data);
  // Takes them over; everything else in `data` (actions included) is discarded.
  explicit ActionFreeView(OfflineDataset&& data);

  int obs_dim() const { return obs_dim_; }
  // Kept transitions (those inside a trajectory).
  int64_t size() const { return size_; }
  // Transitions dropped at the end of the file because no terminal or timeout closed them.
  int64_t dropped_tail() const { return dropped_tail_; }

  // --- per transition (kept transitions only) ---
  std::span<const float> states() const { return states_; }                      // (obs_dim x size)
  const float* state(int64_t i) const { return states_.data() + i * obs_dim_; }  // (obs_dim)
  std::span<const float> rewards() const { return rewards_; }                    // (size)
  std::span<const float> returns_to_go() const { return returns_to_go_; }        // (size) unscaled
  std::span<const uint8_t> terminals() const { return terminals_; }              // (size)
  std::span<const uint8_t> timeouts() const { return timeouts_; }                // (size)

  // --- trajectories ---
  const std::vector<Trajectory>& trajectories() const { return trajectories_; }
  int64_t num_trajectories() const { return static_cast<int64_t>(trajectories_.size()); }

  // --- normalisation statistics (obs_dim each) ---
  std::span<const float> state_mean() const { return state_mean_; }
  std::span<const float> state_std() const { return state_std_; }
  std::span<const float> delta_mean() const { return delta_mean_; }
  std::span<const float> delta_std() const { return delta_std_; }

  // Hash of the view's content (states, rewards, flags): keys planner caches.
  uint64_t content_hash() const { return content_hash_; }
  // Provenance copied from the dataset's metadata (afbench/task, afbench/recipe, ...), if any.
  const std::string& task() const { return task_; }

 private:
  void Build(int64_t file_size);

  int obs_dim_ = 0;
  int64_t size_ = 0;
  int64_t dropped_tail_ = 0;
  std::vector<float> states_;         // (obs_dim x size)
  std::vector<float> rewards_;        // (size)
  std::vector<float> returns_to_go_;  // (size)
  std::vector<uint8_t> terminals_;    // (size)
  std::vector<uint8_t> timeouts_;     // (size)
  std::vector<Trajectory> trajectories_;
  std::vector<float> state_mean_, state_std_;  // (obs_dim)
  std::vector<float> delta_mean_, delta_std_;  // (obs_dim)
  uint64_t content_hash_ = 0;
  std::string task_;
};

// Reads a file straight into a view: actions, next observations and infos are never loaded.
// obs_dim > 0: the task's observation size, checked from the file's header before reading.
ActionFreeView ReadActionFreeView(const std::string& path, int obs_dim = 0);

}  // namespace afb::data
