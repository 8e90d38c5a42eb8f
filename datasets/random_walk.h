// A synthetic dataset for code that only needs something to train and plan on (the planner
// benchmarks, the guided-method tests): `trajectories` random walks of `length` steps in
// `obs_dim` dimensions, each step adding 0.1 N(0, 1) per dimension, rewards uniform in
// [0, reward_max), a timeout at each walk's last step, no terminals and one zero action column.
#pragma once

#include <cstdint>

#include "datasets/offline_dataset.h"

namespace afb::data {

OfflineDataset RandomWalkDataset(int obs_dim, int trajectories, int length, uint64_t seed,
                                 double reward_max);

}  // namespace afb::data
