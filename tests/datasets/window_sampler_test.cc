// Training windows: uniform starts, absolute timesteps, right padding with a mask, epochs,
// determinism; the seeded train/valid split.
#include "datasets/window_sampler.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <map>
#include <numeric>
#include <set>

#include "core/error.h"

namespace afb::data {
namespace {

// Trajectories of the given lengths; 2-D state (traj id, step) so windows are recognisable;
// reward 1 per step.
ActionFreeView MakeView(const std::vector<int>& lengths) {
  OfflineDataset d;
  d.obs_dim = 2;
  d.act_dim = 1;
  for (size_t t = 0; t < lengths.size(); ++t) {
    for (int s = 0; s < lengths[t]; ++s) {
      d.observations.push_back(static_cast<float>(t));
      d.observations.push_back(static_cast<float>(s));
      d.rewards.push_back(1.0f);
      d.terminals.push_back(s == lengths[t] - 1);
      d.timeouts.push_back(0);
      d.actions.push_back(0);
    }
  }
  d.size = static_cast<int64_t>(d.rewards.size());
  return ActionFreeView(std::move(d));
}

std::vector<int64_t> All(const ActionFreeView& v) {
  std::vector<int64_t> ids(v.num_trajectories());
  std::iota(ids.begin(), ids.end(), 0);
  return ids;
}

TEST(WindowSamplerTest, LongTrajectoryWindowsAreContiguousWithAbsoluteTimesteps) {
  const ActionFreeView view = MakeView({30});
  WindowSampler::Options o;
  o.context_len = 5;
  o.rtg_scale = 10.0;
  o.normalize_states = false;
  WindowSampler sampler(view, All(view), o, /*seed=*/1);
  WindowBatch batch;
  batch.Allocate(2, 5, 64);
  std::set<int64_t> starts;
  for (int rep = 0; rep < 20; ++rep) {
    sampler.Sample(&batch);
    for (int b = 0; b < 64; ++b) {
      const int64_t si = batch.start[b];
      ASSERT_GE(si, 0);
      ASSERT_LE(si, 30 - 5);
      starts.insert(si);
      for (int k = 0; k < 5; ++k) {
        const int idx = k + 5 * b;
        EXPECT_EQ(batch.timesteps[idx], si + k);
        EXPECT_EQ(batch.mask[idx], 1.0f);
        EXPECT_EQ(batch.state(k, b)[1], static_cast<float>(si + k));
        // RTG of step s in a 30-step, reward-1 trajectory is 30 - s; scaled by 1/10.
        EXPECT_FLOAT_EQ(batch.returns_to_go[idx], (30.0f - (si + k)) / 10.0f);
      }
    }
  }
  EXPECT_EQ(starts.size(), 26u);  // every start in [0, L-K] occurs
}

TEST(WindowSamplerTest, ShortTrajectoryIsRightPaddedWithMask) {
  const ActionFreeView view = MakeView({3});
  WindowSampler::Options o;
  o.context_len = 6;
  WindowSampler sampler(view, All(view), o, 3);
  WindowBatch batch;
  batch.Allocate(2, 6, 2);
  sampler.Sample(&batch);
  for (int b = 0; b < 2; ++b) {
    EXPECT_EQ(batch.start[b], 0);
    for (int k = 0; k < 6; ++k) {
      const int idx = k + 6 * b;
      EXPECT_EQ(batch.timesteps[idx], k);
      EXPECT_EQ(batch.mask[idx], k < 3 ? 1.0f : 0.0f);
      if (k >= 3) {
        EXPECT_EQ(batch.state(k, b)[0], 0.0f);
        EXPECT_EQ(batch.state(k, b)[1], 0.0f);
        EXPECT_EQ(batch.returns_to_go[idx], 0.0f);
      } else {
        // Normalised with the view's stats: step s -> (s - mean) / std.
        const float want = (k - view.state_mean()[1]) / view.state_std()[1];
        EXPECT_FLOAT_EQ(batch.state(k, b)[1], want);
        EXPECT_FLOAT_EQ(batch.returns_to_go[idx], 3.0f - k);
      }
    }
  }
}

TEST(WindowSamplerTest, EpochsVisitEveryTrajectoryOnceUniformly) {
  const ActionFreeView view = MakeView({4, 8, 12, 20, 5, 30, 9});
  WindowSampler::Options o;
  o.context_len = 4;
  WindowSampler sampler(view, {0, 2, 3, 5, 6}, o, 11);
  WindowBatch batch;
  batch.Allocate(2, 4, 5);
  std::map<int64_t, int> counts;
  for (int e = 0; e < 40; ++e) {
    sampler.Sample(&batch);  // batch size == number of trajectories: one epoch per batch
    std::set<int64_t> seen(batch.trajectory.begin(), batch.trajectory.end());
    EXPECT_EQ(seen, (std::set<int64_t>{0, 2, 3, 5, 6}));
    for (int64_t t : batch.trajectory) ++counts[t];
  }
  EXPECT_EQ(counts.size(), 5u);  // never 1 or 4 (not in the subset)
  EXPECT_EQ(sampler.epoch(), 39);
}

TEST(WindowSamplerTest, SameSeedSameBatchesDifferentSeedDifferent) {
  const ActionFreeView view = MakeView({25, 40, 7, 33});
  WindowSampler::Options o;
  o.context_len = 5;
  WindowSampler a(view, All(view), o, 5), b(view, All(view), o, 5), c(view, All(view), o, 6);
  WindowBatch ba, bb, bc;
  ba.Allocate(2, 5, 16);
  bb.Allocate(2, 5, 16);
  bc.Allocate(2, 5, 16);
  bool differs = false;
  for (int i = 0; i < 5; ++i) {
    a.Sample(&ba);
    b.Sample(&bb);
    c.Sample(&bc);
    EXPECT_EQ(ba.states, bb.states);
    EXPECT_EQ(ba.start, bb.start);
    EXPECT_EQ(ba.trajectory, bb.trajectory);
    differs |= ba.start != bc.start || ba.trajectory != bc.trajectory;
  }
  EXPECT_TRUE(differs);
}

TEST(WindowSamplerTest, RejectsBadInputs) {
  const ActionFreeView view = MakeView({5, 5});
  WindowSampler::Options o;
  EXPECT_THROW(WindowSampler(view, {}, o, 1), Error);
  EXPECT_THROW(WindowSampler(view, {2}, o, 1), Error);
  WindowSampler s(view, {0, 1}, o, 1);
  WindowBatch wrong;
  wrong.Allocate(2, o.context_len + 1, 4);
  EXPECT_THROW(s.Sample(&wrong), Error);
}

TEST(SplitTrainValidTest, SizesFollowTheReferenceAndSeedsAreDeterministic) {
  const TrainValidSplit s = SplitTrainValid(1154, 42);
  EXPECT_EQ(s.train.size(), 1035u);  // floor(1154 / 10) * 9
  EXPECT_EQ(s.valid.size(), 119u);
  std::vector<int64_t> all = s.train;
  all.insert(all.end(), s.valid.begin(), s.valid.end());
  std::sort(all.begin(), all.end());
  std::vector<int64_t> want(1154);
  std::iota(want.begin(), want.end(), 0);
  EXPECT_EQ(all, want);  // a partition
  const TrainValidSplit again = SplitTrainValid(1154, 42);
  EXPECT_EQ(s.train, again.train);
  EXPECT_EQ(s.valid, again.valid);
  EXPECT_NE(SplitTrainValid(1154, 43).train, s.train);
  EXPECT_EQ(SplitTrainValid(9, 1).train.size(), 0u);  // the reference rule, taken literally
  EXPECT_EQ(SplitTrainValid(10, 1).train.size(), 9u);
}

}  // namespace
}  // namespace afb::data

namespace afb::data {
namespace {

TEST(SplitTrainValidTest, OrAllUsesEveryTrajectoryOnBothSidesUnderTen) {
  const TrainValidSplit few = SplitTrainValidOrAll(5, 3);
  EXPECT_EQ(few.train, (std::vector<int64_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(few.valid, few.train);
  const TrainValidSplit many = SplitTrainValidOrAll(25, 3), plain = SplitTrainValid(25, 3);
  EXPECT_EQ(many.train, plain.train);
  EXPECT_EQ(many.valid, plain.valid);
  EXPECT_EQ(many.valid.size(), 7u);  // 25 - floor(25 / 10) * 9
}

}  // namespace
}  // namespace afb::data
