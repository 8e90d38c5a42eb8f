// D4RL's split rule, returns-to-go and normalisation statistics on hand-made datasets with
// known answers; the view never carries actions.
#include "datasets/action_free_view.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <type_traits>

#include "core/error.h"
#include "tests/datasets/test_util.h"

namespace afb::data {
namespace {

// 1-D states s[i] = values[i]; flags from strings like "..T.t" (T terminal, t timeout).
OfflineDataset Hand(const std::vector<float>& states, const std::vector<float>& rewards,
                    const std::string& flags) {
  OfflineDataset d;
  d.size = static_cast<int64_t>(states.size());
  d.obs_dim = 1;
  d.act_dim = 1;
  d.observations = states;
  d.actions.assign(d.size, 9.0f);
  d.rewards = rewards;
  for (char c : flags) {
    d.terminals.push_back(c == 'T');
    d.timeouts.push_back(c == 't');
  }
  return d;
}

TEST(FindTrajectoriesTest, EndsAtTerminalOrTimeoutAndDropsTail) {
  const std::vector<uint8_t> term{0, 1, 0, 0, 0, 1, 0, 0};
  const std::vector<uint8_t> tout{0, 0, 0, 1, 0, 0, 0, 0};
  const std::vector<float> rew{1, 2, 3, 4, 5, 6, 7, 8};
  int64_t kept = 0;
  const auto t = FindTrajectories(term, tout, rew, &kept);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].start, 0);
  EXPECT_EQ(t[0].length, 2);
  EXPECT_TRUE(t[0].terminated);
  EXPECT_EQ(t[0].episode_return, 3);
  EXPECT_EQ(t[1].start, 2);
  EXPECT_EQ(t[1].length, 2);
  EXPECT_FALSE(t[1].terminated);
  EXPECT_EQ(t[2].start, 4);
  EXPECT_EQ(t[2].length, 2);
  EXPECT_EQ(kept, 6);  // transitions 6, 7 never end: dropped
}

TEST(FindTrajectoriesTest, TerminalOnEveryStepGivesOneStepTrajectories) {
  // antmaze-umaze-v0: terminals on every step near the goal -> 1-step trajectories.
  const std::vector<uint8_t> term{0, 0, 1, 1, 1};
  const std::vector<uint8_t> tout(5, 0);
  const std::vector<float> rew{0, 0, 1, 1, 1};
  int64_t kept = 0;
  const auto t = FindTrajectories(term, tout, rew, &kept);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].length, 3);
  EXPECT_EQ(t[1].length, 1);
  EXPECT_EQ(t[2].length, 1);
  EXPECT_EQ(kept, 5);
}

// The task's observation size is checked from the file's header: a file for another task is
// refused in one line naming both sizes, before its rows are read.
TEST(ActionFreeViewTest, FileOfAnotherTaskIsRefusedFromItsHeader) {
  const std::string dir = testing_util::TempDir("afv_task");
  const std::string path = dir + "/five.hdf5";
  WriteDataset(path, testing_util::MakeToyDataset(300, 5, 2));
  EXPECT_EQ(ReadActionFreeView(path, 5).obs_dim(), 5);
  try {
    ReadActionFreeView(path, 11);
    FAIL() << "read a 5-wide file as an 11-wide task";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'observations' has 5 columns, the task's env has 11"),
              std::string::npos)
        << e.what();
  }
}

TEST(ActionFreeViewTest, ReturnsToGoAndStatistics) {
  // Trajectories: [0 1 2] (terminal), [10 12] (timeout); tail [50] dropped.
  const OfflineDataset d = Hand({0, 1, 2, 10, 12, 50}, {1, 2, 3, 10, 20, 99}, "..T.t.");
  const ActionFreeView v(d);
  EXPECT_EQ(v.size(), 5);
  EXPECT_EQ(v.dropped_tail(), 1);
  ASSERT_EQ(v.num_trajectories(), 2);
  EXPECT_EQ(std::vector<float>(v.returns_to_go().begin(), v.returns_to_go().end()),
            (std::vector<float>{6, 5, 3, 30, 20}));
  // State stats over kept states {0,1,2,10,12}: mean 5, population var 24.8.
  EXPECT_NEAR(v.state_mean()[0], 5.0, 1e-6);
  EXPECT_NEAR(v.state_std()[0], std::sqrt(24.8) + 1e-6, 1e-5);
  // Deltas inside trajectories only: {1, 1, 2} (not 10-2 across the boundary).
  EXPECT_NEAR(v.delta_mean()[0], 4.0 / 3.0, 1e-6);
  const double var = (2 * std::pow(1 - 4.0 / 3, 2) + std::pow(2 - 4.0 / 3, 2)) / 3;
  EXPECT_NEAR(v.delta_std()[0], std::sqrt(var) + 1e-6, 1e-6);
  EXPECT_EQ(v.state(4)[0], 12);
  EXPECT_EQ(v.terminals().size(), 5u);
}

TEST(ActionFreeViewTest, MultiDimStatisticsPerColumn) {
  // Terminals at 12 and 25, a timeout at 19: three trajectories covering all 26 steps.
  OfflineDataset d = testing_util::MakeToyDataset(26, 3, 2);
  const ActionFreeView v(d);
  EXPECT_EQ(v.size(), 26);
  EXPECT_EQ(v.num_trajectories(), 3);
  // Column k = i + k/4: mean 12.5 + k/4, same spread for every column, deltas all exactly 1.
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(v.state_mean()[k], 12.5 + 0.25 * k, 1e-5);
    EXPECT_NEAR(v.state_std()[k], std::sqrt((26.0 * 26 - 1) / 12) + 1e-6, 1e-5);
    EXPECT_NEAR(v.delta_mean()[k], 1.0, 1e-6);
    EXPECT_NEAR(v.delta_std()[k], 1e-6, 1e-7);
  }
}

TEST(ActionFreeViewTest, MoveConstructionMatchesCopy) {
  OfflineDataset d = testing_util::MakeToyDataset(100, 4, 2);
  const ActionFreeView a(d);
  const ActionFreeView b(std::move(d));
  EXPECT_EQ(a.content_hash(), b.content_hash());
  EXPECT_EQ(a.num_trajectories(), b.num_trajectories());
}

TEST(ActionFreeViewTest, NoCompleteTrajectoryIsAnError) {
  const OfflineDataset d = Hand({1, 2, 3}, {0, 0, 0}, "...");
  EXPECT_THROW(ActionFreeView{d}, Error);
}

TEST(ActionFreeViewTest, ReadFromFileSkipsActions) {
  const std::string path = testing_util::TempDir("view") + "/toy.hdf5";
  WriteDataset(path, testing_util::MakeToyDataset(300, 5, 2));
  const ActionFreeView v = ReadActionFreeView(path);
  const ActionFreeView w(testing_util::MakeToyDataset(300, 5, 2));
  EXPECT_EQ(v.content_hash(), w.content_hash());
  EXPECT_EQ(v.obs_dim(), 5);
  EXPECT_EQ(v.dropped_tail(), 0);  // the last step (299) is a timeout
}

// The view has no way to reach actions: no member mentions them.
template <typename T>
concept HasActions = requires(const T& t) {
  t.actions();
};
template <typename T>
concept HasActionField = requires(const T& t) {
  t.actions;
};
static_assert(!HasActions<ActionFreeView>);
static_assert(!HasActionField<ActionFreeView>);

}  // namespace
}  // namespace afb::data
