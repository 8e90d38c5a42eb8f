// Synthetic action-free datasets with known structure, for planner tests.
#pragma once

#include <functional>
#include <vector>

#include "datasets/action_free_view.h"

namespace afb::planners::testing {

// n trajectories of `length` steps; step(traj, t, state_t) -> (state_{t+1}, reward_t).
// initial(traj) gives state_0. Every trajectory ends on a timeout.
inline data::ActionFreeView MakeView(
    int obs_dim, int n, int length, const std::function<std::vector<float>(int)>& initial,
    const std::function<float(int traj, int t, std::vector<float>* state)>& step) {
  data::OfflineDataset d;
  d.obs_dim = obs_dim;
  d.act_dim = 1;
  for (int j = 0; j < n; ++j) {
    std::vector<float> s = initial(j);
    for (int t = 0; t < length; ++t) {
      d.observations.insert(d.observations.end(), s.begin(), s.end());
      d.actions.push_back(0);
      d.rewards.push_back(step(j, t, &s));
      d.terminals.push_back(0);
      d.timeouts.push_back(t == length - 1);
    }
  }
  d.size = int64_t(d.rewards.size());
  return data::ActionFreeView(std::move(d));
}

}  // namespace afb::planners::testing
