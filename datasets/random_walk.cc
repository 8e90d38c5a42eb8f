#include "datasets/random_walk.h"

#include <vector>

#include "core/rng.h"

namespace afb::data {

OfflineDataset RandomWalkDataset(int obs_dim, int trajectories, int length, uint64_t seed,
                                 double reward_max) {
  OfflineDataset d;
  d.obs_dim = obs_dim;
  d.act_dim = 1;
  Rng rng(seed);
  for (int j = 0; j < trajectories; ++j) {
    std::vector<float> s(obs_dim, 0.f);
    for (int t = 0; t < length; ++t) {
      for (float& x : s) x += 0.1f * float(rng.Normal());
      d.observations.insert(d.observations.end(), s.begin(), s.end());
      d.actions.push_back(0.f);
      d.rewards.push_back(float(rng.Uniform(0, reward_max)));
      d.terminals.push_back(0);
      d.timeouts.push_back(t == length - 1);
    }
  }
  d.size = int64_t(d.rewards.size());
  return d;
}

}  // namespace afb::data
