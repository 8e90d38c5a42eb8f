// The action-free data the planner benchmarks train and plan on: 200 random walks of 200 steps
// in the locomotion state dimension (17), rewards uniform in [0, 1) (datasets/random_walk.h).
#pragma once

#include "datasets/action_free_view.h"
#include "datasets/random_walk.h"

namespace afb::planners {

inline constexpr int kBenchStateDim = 17;

inline const data::ActionFreeView& RandomWalkView() {
  static const data::ActionFreeView view(
      data::RandomWalkDataset(kBenchStateDim, 200, 200, /*seed=*/1, /*reward_max=*/1.0));
  return view;
}

}  // namespace afb::planners
