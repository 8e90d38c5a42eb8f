// How well a pretrained planner plans, offline: along trajectories of its dataset that its
// pretraining held out, the planner sees each state as the online loop would show it (Plan on
// s_t, then Observe on s_t+1) and its target s~(t+1) is compared with the trajectory's real next
// state in the units of the guiding reward, e = ||(s_t+1 - s~(t+1)) / sigma_D|| (r_g = -e).
// Two numbers come out: the mean e on the best-return trajectories (does it plan where good
// behaviour goes?) and the correlation, over trajectories, of their mean r_g with their return
// (does r_g rank behaviour as the return does?).
#pragma once

#include <cstdint>
#include <vector>

#include "algos/planners/planner.h"
#include "datasets/action_free_view.h"

namespace afb::planners {

struct TrajectoryPlanError {
  int64_t trajectory = 0;  // index in view.trajectories()
  double episode_return = 0;
  int64_t steps = 0;      // planned steps (transitions with a next state, up to max_steps)
  double mean_error = 0;  // mean e over them
};

struct PlanQuality {
  std::vector<TrajectoryPlanError> trajectories;  // in the order given
  int best_count = 0;                             // the best-return trajectories of error_best
  double error_best = 0;                          // mean e per step over those
  double error_all = 0;                           // mean e per step over all of them
  double pearson = 0, spearman = 0;  // mean r_g against return over trajectories; NaN under 3
  int64_t planned_steps = 0;
  double plan_seconds = 0;  // in Plan calls, summed over the batches
};

// Plans along `trajectories` of `view`, num_envs at a time (a finished one's env slot is Reset
// and takes the next), at most max_steps steps each (0: all). `best_fraction` of them, at least
// one, by return, make error_best. Results do not depend on num_envs beyond what the planner's
// own batching does.
PlanQuality EvaluatePlanQuality(Planner& planner, const data::ActionFreeView& view,
                                const std::vector<int64_t>& trajectories, int num_envs,
                                int64_t max_steps, double best_fraction);

// `count` of `ids` at evenly spaced ranks of their return, the best and the worst among them, in
// rank order best first; all of them, in that order, when count is 0 or not below their number.
std::vector<int64_t> SpreadByReturn(const data::ActionFreeView& view, std::vector<int64_t> ids,
                                    int64_t count);

// Pearson's r and Spearman's rho (Pearson's r of the ranks, ties given their mean rank); NaN
// for under 3 pairs or a constant side.
double PearsonR(const std::vector<double>& x, const std::vector<double>& y);
double SpearmanRho(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace afb::planners
