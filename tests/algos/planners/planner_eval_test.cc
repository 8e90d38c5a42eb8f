#include "algos/planners/planner_eval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "synthetic.h"

namespace afb::planners {
namespace {

// Plans goal = obs + k, k the Observe calls since the env's last Reset, so a slot that is not
// reset between trajectories, or is fed the wrong state, changes the numbers. sigma_D = 2.
class CountingPlanner : public Planner {
 public:
  explicit CountingPlanner(int d) : d_(d), std_(d, 2.0f) {}
  int obs_dim() const override { return d_; }
  int num_envs() const override { return static_cast<int>(k_.size()); }
  std::string kind() const override { return "counting"; }
  std::span<const float> state_std() const override { return std_; }
  void Allocate(int n) override { k_.assign(n, 0); }
  void Reset(std::span<const uint8_t> mask) override {
    for (size_t i = 0; i < k_.size(); ++i)
      if (mask[i]) k_[i] = 0, ++resets;
  }
  void Plan(const float* obs, float* goal) override {
    for (size_t i = 0; i < k_.size(); ++i)
      for (int j = 0; j < d_; ++j) goal[i * d_ + j] = obs[i * d_ + j] + static_cast<float>(k_[i]);
  }
  void Observe(const float*, const float*) override {
    for (int& k : k_) ++k;
  }
  void SaveState(BinaryWriter&) const override {}
  void LoadState(BinaryReader&) override {}
  int resets = 0;

 private:
  int d_;
  std::vector<float> std_;
  std::vector<int> k_;
};

constexpr int kD = 3, kTrajectories = 5, kLength = 6;

// Trajectory j moves every coordinate by j + 1 per step and earns j per step.
data::ActionFreeView View() {
  return testing::MakeView(
      kD, kTrajectories, kLength, [](int j) { return std::vector<float>(kD, float(10 * j)); },
      [](int j, int, std::vector<float>* s) {
        for (float& x : *s) x += float(j + 1);
        return float(j);
      });
}

// Mean e over trajectory j's first `steps` steps: at step t the target is s_t + t, the next
// state s_t + j + 1, so e = sqrt(D) |j + 1 - t| / 2.
double Expected(int j, int steps) {
  double sum = 0;
  for (int t = 0; t < steps; ++t) sum += std::sqrt(double(kD)) * std::abs(j + 1 - t) / 2;
  return sum / steps;
}

TEST(PlannerEvalTest, ErrorsPerTrajectoryAtAnyBatchSize) {
  const data::ActionFreeView view = View();
  const std::vector<int64_t> ids = {0, 1, 2, 3, 4};
  for (int envs : {1, 2, 5, 8}) {
    CountingPlanner p(kD);
    const PlanQuality q = EvaluatePlanQuality(p, view, ids, envs, 0, 0.2);
    ASSERT_EQ(q.trajectories.size(), 5u);
    for (int j = 0; j < kTrajectories; ++j) {
      EXPECT_EQ(q.trajectories[j].trajectory, j);
      EXPECT_EQ(q.trajectories[j].steps, kLength - 1) << envs;
      EXPECT_NEAR(q.trajectories[j].mean_error, Expected(j, kLength - 1), 1e-6) << j << " " << envs;
      EXPECT_DOUBLE_EQ(q.trajectories[j].episode_return, j * kLength);
    }
    EXPECT_EQ(q.planned_steps, kTrajectories * (kLength - 1));
    EXPECT_EQ(p.resets, kTrajectories);  // each slot reset once per finished trajectory
    // the best 20% by return: trajectory 4 alone
    EXPECT_EQ(q.best_count, 1);
    EXPECT_NEAR(q.error_best, Expected(4, kLength - 1), 1e-6);
    double all = 0;
    for (int j = 0; j < kTrajectories; ++j) all += Expected(j, kLength - 1);
    EXPECT_NEAR(q.error_all, all / kTrajectories, 1e-6);
  }
}

TEST(PlannerEvalTest, MaxStepsAndCorrelationOfRgWithReturn) {
  const data::ActionFreeView view = View();
  CountingPlanner p(kD);
  // two steps each: e = sqrt(3)/2 * (j + 1, j): larger for better trajectories, so r_g = -e
  // falls as the return rises, in the same order: rho = -1
  const PlanQuality q = EvaluatePlanQuality(p, view, {4, 3, 2, 1, 0}, 2, 2, 0.4);
  EXPECT_EQ(q.planned_steps, 10);
  for (const TrajectoryPlanError& r : q.trajectories) {
    EXPECT_EQ(r.steps, 2);
    EXPECT_NEAR(r.mean_error, Expected(static_cast<int>(r.trajectory), 2), 1e-6);
  }
  EXPECT_NEAR(q.spearman, -1.0, 1e-12);
  EXPECT_NEAR(q.pearson, -1.0, 1e-6);
  EXPECT_EQ(q.best_count, 2);  // trajectories 4 and 3
  EXPECT_NEAR(q.error_best, (Expected(4, 2) + Expected(3, 2)) / 2, 1e-6);
}

TEST(PlannerEvalTest, SpreadByReturnKeepsTheBestAndTheWorst) {
  const data::ActionFreeView view = View();
  EXPECT_EQ(SpreadByReturn(view, {0, 1, 2, 3, 4}, 3), (std::vector<int64_t>{4, 2, 0}));
  EXPECT_EQ(SpreadByReturn(view, {2, 0, 4}, 0), (std::vector<int64_t>{4, 2, 0}));
  EXPECT_EQ(SpreadByReturn(view, {2, 0, 4}, 1), (std::vector<int64_t>{4}));
}

TEST(PlannerEvalTest, CorrelationsMatchScipy) {
  // scipy.stats.pearsonr / spearmanr of these (y has a tie)
  const std::vector<double> x = {1, 2, 3, 4, 5}, y = {2, 4, 5, 4, 5};
  EXPECT_NEAR(PearsonR(x, y), 0.7745966692414834, 1e-12);
  EXPECT_NEAR(SpearmanRho(x, y), 0.7378647873726218, 1e-12);
  EXPECT_TRUE(std::isnan(PearsonR({1, 2}, {1, 2})));
  EXPECT_TRUE(std::isnan(SpearmanRho({1, 1, 1}, {1, 2, 3})));
}

}  // namespace
}  // namespace afb::planners
