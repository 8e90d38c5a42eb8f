#include "algos/planners/planner_eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <vector>

#include "core/error.h"

namespace afb::planners {
namespace {

// Ranks 1..n, ties given the mean of the ranks they span.
std::vector<double> Ranks(const std::vector<double>& x) {
  std::vector<size_t> order(x.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return x[a] < x[b]; });
  std::vector<double> rank(x.size());
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    while (j + 1 < order.size() && x[order[j + 1]] == x[order[i]]) ++j;
    for (size_t k = i; k <= j; ++k) rank[order[k]] = 0.5 * static_cast<double>(i + j) + 1;
    i = j + 1;
  }
  return rank;
}

}  // namespace

double PearsonR(const std::vector<double>& x, const std::vector<double>& y) {
  AFB_CHECK_EQ(x.size(), y.size(), "PearsonR: sides of different lengths");
  const size_t n = x.size();
  if (n < 3) return NAN;
  const double mx = std::accumulate(x.begin(), x.end(), 0.0) / n;
  const double my = std::accumulate(y.begin(), y.end(), 0.0) / n;
  double sxy = 0, sxx = 0, syy = 0;
  for (size_t i = 0; i < n; ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  if (sxx == 0 || syy == 0) return NAN;
  return sxy / std::sqrt(sxx * syy);
}

double SpearmanRho(const std::vector<double>& x, const std::vector<double>& y) {
  return PearsonR(Ranks(x), Ranks(y));
}

std::vector<int64_t> SpreadByReturn(const data::ActionFreeView& view, std::vector<int64_t> ids,
                                    int64_t count) {
  const auto& tr = view.trajectories();
  std::stable_sort(ids.begin(), ids.end(), [&](int64_t a, int64_t b) {
    return tr[a].episode_return > tr[b].episode_return;
  });
  const auto n = static_cast<int64_t>(ids.size());
  if (count <= 0 || count >= n) return ids;
  std::vector<int64_t> out;
  for (int64_t k = 0; k < count; ++k)  // ranks 0 and n-1 included
    out.push_back(ids[count == 1 ? 0 : k * (n - 1) / (count - 1)]);
  return out;
}

PlanQuality EvaluatePlanQuality(Planner& planner, const data::ActionFreeView& view,
                                const std::vector<int64_t>& trajectories, int num_envs,
                                int64_t max_steps, double best_fraction) {
  AFB_CHECK_GE(num_envs, 1);
  const int D = view.obs_dim();
  AFB_CHECK_EQ(planner.obs_dim(), D, "EvaluatePlanQuality: the planner's state size");
  const std::span<const float> sigma = planner.state_std();
  const auto& tr = view.trajectories();
  PlanQuality q;
  q.trajectories.resize(trajectories.size());

  // One slot per env: the trajectory it follows (its position in `trajectories`, -1 idle), the
  // step, and the sum of e so far.
  struct Slot {
    int64_t item = -1, t = 0, steps = 0;
    double error = 0;
  };
  const int N = num_envs;
  std::vector<Slot> slots(N);
  size_t next = 0;
  std::vector<uint8_t> mask(N, 0);
  auto start = [&](Slot* s) {
    *s = Slot{};
    while (next < trajectories.size()) {
      const int64_t item = static_cast<int64_t>(next++);
      const data::Trajectory& t = tr.at(trajectories[item]);
      int64_t steps = t.length - 1;  // transitions with a next state inside the trajectory
      if (max_steps > 0) steps = std::min(steps, max_steps);
      q.trajectories[item] = {trajectories[item], t.episode_return, 0, NAN};
      if (steps <= 0) continue;  // a single-step trajectory: nothing to plan
      s->item = item;
      s->steps = steps;
      return;
    }
  };
  planner.Allocate(N);
  for (Slot& s : slots) start(&s);
  std::vector<float> obs(static_cast<size_t>(D) * N, 0.0f), goal(obs.size()), obs_next(obs.size());
  std::vector<float> reward(N, 0.0f);
  while (std::any_of(slots.begin(), slots.end(), [](const Slot& s) { return s.item >= 0; })) {
    for (int i = 0; i < N; ++i)
      if (slots[i].item >= 0) {
        const int64_t row = tr[trajectories[slots[i].item]].start + slots[i].t;
        std::copy_n(view.state(row), D, obs.data() + static_cast<size_t>(i) * D);
        std::copy_n(view.state(row + 1), D, obs_next.data() + static_cast<size_t>(i) * D);
        reward[i] = view.rewards()[row];
      }  // an idle slot plans on whatever it last held; its plans are not counted
    const auto t0 = std::chrono::steady_clock::now();
    planner.Plan(obs.data(), goal.data());
    q.plan_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    planner.Observe(obs_next.data(), reward.data());
    std::fill(mask.begin(), mask.end(), 0);
    for (int i = 0; i < N; ++i) {
      Slot& s = slots[i];
      if (s.item < 0) continue;
      double sq = 0;
      for (int d = 0; d < D; ++d) {
        const size_t k = static_cast<size_t>(i) * D + d;
        const double z = (obs_next[k] - goal[k]) / sigma[d];
        sq += z * z;
      }
      s.error += std::sqrt(sq);
      ++q.planned_steps;
      if (++s.t < s.steps) continue;
      TrajectoryPlanError& r = q.trajectories[s.item];
      r.steps = s.steps;
      r.mean_error = s.error / static_cast<double>(s.steps);
      mask[i] = 1;
      start(&s);
    }
    if (std::any_of(mask.begin(), mask.end(), [](uint8_t m) { return m != 0; }))
      planner.Reset(mask);
  }

  // the summaries, over trajectories with planned steps
  std::vector<const TrajectoryPlanError*> done;
  for (const TrajectoryPlanError& r : q.trajectories)
    if (r.steps > 0) done.push_back(&r);
  std::vector<double> rg, ret;
  double err_sum = 0;
  int64_t steps = 0;
  for (const TrajectoryPlanError* r : done) {
    rg.push_back(-r->mean_error);
    ret.push_back(r->episode_return);
    err_sum += r->mean_error * r->steps;
    steps += r->steps;
  }
  q.error_all = steps > 0 ? err_sum / steps : NAN;
  q.pearson = PearsonR(rg, ret);
  q.spearman = SpearmanRho(rg, ret);
  std::stable_sort(done.begin(), done.end(),
                   [](const TrajectoryPlanError* a, const TrajectoryPlanError* b) {
                     return a->episode_return > b->episode_return;
                   });
  q.best_count = done.empty() ? 0
                              : std::max(1, static_cast<int>(std::floor(
                                                best_fraction * static_cast<double>(done.size()))));
  double best_sum = 0;
  int64_t best_steps = 0;
  for (int k = 0; k < q.best_count; ++k) {
    best_sum += done[k]->mean_error * done[k]->steps;
    best_steps += done[k]->steps;
  }
  q.error_best = best_steps > 0 ? best_sum / best_steps : NAN;
  return q;
}

}  // namespace afb::planners
