// The antmaze generator: D4RL's waypoint driver on a known maze, the goal sampler, the D4RL-v0
// relabelling rule, and small generated datasets (layout, determinism across thread counts,
// HDF5 round trip, validation, h5py dtypes).
#include "datagen/antmaze_recipe.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <set>

#include "algos/sac/sac.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "datagen/antmaze_waypoints.h"
#include "datagen/behavior_train.h"
#include "datagen/dataset_report.h"
#include "datagen/policy_rollout.h"
#include "datasets/inspect.h"
#include "datasets/replay_check.h"
#include "datasets/tasks.h"
#include "envs/maze_layout.h"

namespace afb::data {
namespace {

using envs::Cell;

// --- waypoint driver ---

TEST(AntMazeWaypointsTest, BfsNextCellsAlongTheUmaze) {
  const envs::MazeLayout& umaze = envs::AntMazeDataLayout("umaze");
  const AntMazeWaypointDriver driver(umaze);
  const Cell goal{3, 1};
  // the U from the start cell to the goal cell
  const std::vector<Cell> path = {{1, 1}, {1, 2}, {1, 3}, {2, 3}, {3, 3}, {3, 2}, {3, 1}};
  for (size_t k = 0; k + 1 < path.size(); ++k)
    EXPECT_EQ(driver.NextCell(path[k], goal), path[k + 1]) << "step " << k;
  EXPECT_EQ(driver.NextCell(goal, goal), goal);
  // D4RL's half-cell-off mapping can put the robot in a wall cell: the BFS still answers with
  // the open neighbour closest to the target
  EXPECT_EQ(driver.NextCell({2, 2}, goal), (Cell{3, 2}));
  EXPECT_EQ(driver.NextCell({2, 1}, goal), (Cell{3, 1}));
  // and back the other way, from the goal to the start
  for (size_t k = path.size() - 1; k > 0; --k)
    EXPECT_EQ(driver.NextCell(path[k], path[0]), path[k - 1]) << "step " << k;
}

TEST(AntMazeWaypointsTest, WaypointIsNoisyCellCenterOrTheTargetItself) {
  const envs::MazeLayout& umaze = envs::AntMazeDataLayout("umaze");
  const AntMazeWaypointDriver driver(umaze);
  const Eigen::Vector2d target(0.7, 8.6);
  Rng rng(3);
  for (int k = 0; k < 200; ++k) {
    // at the start (D4RL cell (1,1)): the next cell (1,2), center (4,0), + U(0,1) per axis
    const Eigen::Vector2d w = driver.Waypoint({0.3, 0.2}, target, rng);
    ASSERT_GE(w.x(), 4.0);
    ASSERT_LT(w.x(), 5.0);
    ASSERT_GE(w.y(), 0.0);
    ASSERT_LT(w.y(), 1.0);
  }
  // next to the goal cell (D4RL cell (3,2)): the target, exactly, without drawing noise
  Rng a(4), b(4);
  EXPECT_EQ(driver.Waypoint({4.5, 8.2}, target, a), target);
  EXPECT_EQ(a.Next(), b.Next());
  EXPECT_EQ(driver.Waypoint({0.9, 8.9}, target, a), target);  // in the goal cell
}

TEST(AntMazeWaypointsTest, PointFollowingWaypointsTraversesTheUmaze) {
  // a point moving 0.3 m per step along the goal direction visits the U's cells in order
  const envs::MazeLayout& umaze = envs::AntMazeDataLayout("umaze");
  const AntMazeWaypointDriver driver(umaze);
  const Eigen::Vector2d target(0.75, 8.75);
  Rng rng(9);
  Eigen::Vector2d xy(0.05, 0.05);
  std::vector<Cell> visited = {envs::AntMazeCellAt(umaze, xy)};
  int steps = 0;
  for (; steps < 400 && (xy - target).norm() > 0.5; ++steps) {
    const Eigen::Vector2d dir = GoalDirection(xy, driver.Waypoint(xy, target, rng));
    ASSERT_NEAR(dir.norm(), 10.0, 1e-9);
    xy += 0.03 * dir;
    const Cell c = envs::AntMazeCellAt(umaze, xy);
    ASSERT_FALSE(umaze.IsWall(c)) << "step " << steps << " at " << xy.transpose();
    if (!(c == visited.back())) visited.push_back(c);
  }
  EXPECT_LE((xy - target).norm(), 0.5);
  const std::vector<Cell> expected = {{1, 1}, {1, 2}, {1, 3}, {2, 3}, {3, 3}, {3, 2}, {3, 1}};
  EXPECT_EQ(visited, expected);
}

TEST(AntMazeWaypointsTest, GoalDirectionHasNorm10) {
  EXPECT_EQ(GoalDirection({1, 1}, {4, 5}), Eigen::Vector2d(6, 8));
  EXPECT_EQ(GoalDirection({1, 1}, {1, 1}), Eigen::Vector2d::Zero());
}

TEST(AntMazeWaypointsTest, GoalSamplerMatchesD4rlRanges) {
  const envs::MazeLayout& umaze = envs::AntMazeDataLayout("umaze");
  Rng rng(1);
  for (int k = 0; k < 500; ++k) {
    const Eigen::Vector2d g = SampleAntMazeGoal(umaze, umaze.goal_cells(), rng);
    ASSERT_GE(g.x(), 0.0);  // center (0, 8) + U(0,1) + U(0,0.5) per axis
    ASSERT_LT(g.x(), 1.5);
    ASSERT_GE(g.y(), 8.0);
    ASSERT_LT(g.y(), 9.5);
  }
}

TEST(AntMazeWaypointsTest, RelabelUsesTheNextRowAndZeroesTheLast) {
  // obs_dim 3; xy of rows: far, within 0.5, exactly 0.5 away, far, within
  const Eigen::Vector2d goal(2.0, 3.0);
  const std::vector<float> obs = {9, 9, 7, 2.1f, 3.2f, 7, 2.5f, 3, 7, 0, 0, 7, 2, 3, 7};
  std::vector<float> rewards;
  std::vector<uint8_t> terminals;
  RelabelAntMazeRewards(obs, 3, 5, goal, &rewards, &terminals);
  EXPECT_EQ(rewards, (std::vector<float>{1, 1, 0, 1, 0}));
  EXPECT_EQ(terminals, (std::vector<uint8_t>{1, 1, 0, 1, 0}));
  EXPECT_THROW(RelabelAntMazeRewards(obs, 3, 6, goal, &rewards, &terminals), Error);
}

// --- generated datasets (a random-init goal reacher: the layout, not the skill, is tested) ---

class AntMazeRecipeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = ::testing::TempDir() + "afb_antmaze_recipe";
    std::filesystem::create_directories(dir_);
    sac::SacConfig c;
    c.obs_dim = 29;
    c.act_dim = 8;
    c.buffer_size = 1;
    c.batch_size = 1;
    c.seed = 5;
    sac::SacAgent agent(c);
    policy_ = dir_ + "/reacher.policy";
    SaveBehaviorPolicy(agent, policy_, {{"commit", "test"}});
  }
  static AntMazeRecipe Small(const std::string& task) {
    AntMazeRecipe r;
    r.task = FindTask(task);
    r.size = 1500;
    r.seed = 11;
    r.num_envs = 3;
    r.max_episode_steps = 120;  // episodes of 121 steps
    r.policy = policy_;
    r.progress = ProgressBar::Mode::kNever;
    return r;
  }
  static std::string dir_, policy_;
};
std::string AntMazeRecipeTest::dir_, AntMazeRecipeTest::policy_;

TEST_F(AntMazeRecipeTest, UmazeLayoutEpisodesAndRelabelling) {
  AntMazeStats st;
  AntMazeRecipe one = Small("antmaze-umaze");
  one.after_reach = AntMazeRecipe::AfterReach::kOneTarget;
  const OfflineDataset d = MakeAntMazeDataset(one, &st);
  ASSERT_EQ(d.size, 1500);
  EXPECT_EQ(d.obs_dim, 29);
  EXPECT_EQ(d.act_dim, 8);
  // whole 121-step episodes, the last one cut without a flag
  for (int64_t t = 0; t < d.size; ++t) EXPECT_EQ(d.timeouts[t], (t + 1) % 121 == 0) << t;
  EXPECT_EQ(st.episodes, 13);
  // observations are the stored physics state; the target is constant within an episode, on
  // the goal cell; episodes start at the origin (fixed start)
  for (int64_t t = 0; t < d.size; ++t) {
    for (int j = 0; j < 15; ++j) ASSERT_EQ(d.observations[29 * t + j], d.qpos[15 * t + j]);
    for (int j = 0; j < 14; ++j) ASSERT_EQ(d.observations[29 * t + 15 + j], d.qvel[14 * t + j]);
    const int64_t first = t - t % 121;
    ASSERT_EQ(d.goals[2 * t], d.goals[2 * first]);
    ASSERT_EQ(d.goals[2 * t + 1], d.goals[2 * first + 1]);
    ASSERT_GE(d.goals[2 * t + 1], 8.0f);
    if (t % 121 == 0) {
      EXPECT_LT(std::abs(d.observations[29 * t]), 0.11f);
      EXPECT_LT(std::abs(d.observations[29 * t + 1]), 0.11f);
    }
    for (int j = 0; j < 8; ++j) ASSERT_LE(std::abs(d.actions[8 * t + j]), 1.0f);
  }
  // rewards and terminals follow the relabelling rule for the recorded eval goal
  const Eigen::Vector2d goal(std::get<double>(d.metadata.at("afbench/eval_goal_x")),
                             std::get<double>(d.metadata.at("afbench/eval_goal_y")));
  std::vector<float> r;
  std::vector<uint8_t> term;
  RelabelAntMazeRewards(d.observations, 29, d.size, goal, &r, &term);
  EXPECT_EQ(r, d.rewards);
  EXPECT_EQ(term, d.terminals);
  EXPECT_EQ(std::get<std::string>(d.metadata.at(kMetaTask)), "antmaze-umaze");
}

// Pass-through: within reach_radius of its target the ant is given a new target on an open cell,
// in the same episode (no reset); with one target per episode it keeps its first.
TEST_F(AntMazeRecipeTest, PassThroughGivesANewTargetWhenOneIsReached) {
  AntMazeRecipe r = Small("antmaze-umaze-diverse");
  r.reach_radius = 4.0;  // a random-init reacher barely moves: reach from where it starts
  AntMazeStats st;
  const OfflineDataset d = MakeAntMazeDataset(r, &st);
  int changes = 0;
  for (int64_t t = 0; t + 1 < d.size; ++t) {
    if (d.timeouts[t]) continue;  // a new episode: a new first target anyway
    const Eigen::Vector2d g(d.goals[2 * t], d.goals[2 * t + 1]);
    const Eigen::Vector2d next_g(d.goals[2 * t + 2], d.goals[2 * t + 3]);
    if (g == next_g) continue;
    ++changes;
    // the row after the step that reached it: the ant within the radius of the old target
    const Eigen::Vector2d xy(d.observations[29 * (t + 1)], d.observations[29 * (t + 1) + 1]);
    EXPECT_LE((xy - g.cast<double>()).norm(), 4.0 + 1e-5) << t;
  }
  EXPECT_GT(changes, 3);
  EXPECT_EQ(std::get<std::string>(d.metadata.at("afbench/after_reach")), "pass-through");
  r.after_reach = AntMazeRecipe::AfterReach::kOneTarget;
  const OfflineDataset one = MakeAntMazeDataset(r);
  for (int64_t t = 0; t + 1 < one.size; ++t)
    if (!one.timeouts[t]) {
      ASSERT_EQ(one.goals[2 * t], one.goals[2 * t + 2]) << t;
      ASSERT_EQ(one.goals[2 * t + 1], one.goals[2 * t + 3]) << t;
    }
  EXPECT_EQ(std::get<std::string>(one.metadata.at("afbench/after_reach")), "one-target");
}

TEST_F(AntMazeRecipeTest, SameDataAtOneAndTwoThreads) {
  AntMazeRecipe one = Small("antmaze-umaze-diverse"), two = one;
  one.threads = 1;
  two.threads = 2;
  const OfflineDataset a = MakeAntMazeDataset(one), b = MakeAntMazeDataset(two);
  EXPECT_EQ(ContentHash(a), ContentHash(b));
  AntMazeRecipe other = one;
  other.seed = 12;
  EXPECT_NE(ContentHash(a), ContentHash(MakeAntMazeDataset(other)));
}

TEST_F(AntMazeRecipeTest, DiverseHasVariedStartsAndGoals) {
  const OfflineDataset d = MakeAntMazeDataset(Small("antmaze-umaze-diverse"));
  std::set<std::pair<int, int>> start_cells, goal_cells;
  const envs::MazeLayout& umaze = envs::AntMazeDataLayout("umaze");
  for (int64_t t = 0; t < d.size; t += 121) {
    const Cell s = envs::AntMazeCellAt(umaze, {d.observations[29 * t], d.observations[29 * t + 1]});
    const Cell g = envs::AntMazeCellAt(umaze, {d.goals[2 * t], d.goals[2 * t + 1]});
    start_cells.insert({s.row, s.col});
    goal_cells.insert({g.row, g.col});
  }
  EXPECT_GE(start_cells.size(), 3u);
  EXPECT_GE(goal_cells.size(), 3u);
}

TEST_F(AntMazeRecipeTest, MediumAndLargeTargetsComeFromTheDataMaps) {
  for (const char* task : {"antmaze-medium-play", "antmaze-large-diverse"}) {
    AntMazeRecipe r = Small(task);
    r.size = 400;
    r.max_episode_steps = 20;
    const OfflineDataset d = MakeAntMazeDataset(r);
    const bool play = std::string(task).ends_with("play");
    const envs::MazeLayout& layout = envs::AntMazeDataLayout(play ? "medium" : "large");
    std::set<std::pair<int, int>> goal_cells;
    for (int64_t t = 0; t < d.size; t += 21) {
      const Cell g = envs::AntMazeCellAt(layout, {d.goals[2 * t], d.goals[2 * t + 1]});
      ASSERT_FALSE(layout.IsWall(g)) << task;
      if (play) {
        ASSERT_EQ(layout.At(g), 'G') << task;
      }
      goal_cells.insert({g.row, g.col});
    }
    EXPECT_GE(goal_cells.size(), play ? 2u : 5u) << task;
  }
}

TEST_F(AntMazeRecipeTest, FileRoundTripValidatesAndReadsInH5py) {
  const OfflineDataset d = MakeAntMazeDataset(Small("antmaze-umaze"));
  const std::string path = dir_ + "/umaze.hdf5";
  WriteDataset(path, d);
  const OfflineDataset back = ReadDataset(path);
  EXPECT_EQ(ContentHash(back), ContentHash(d));
  DatasetExpectations e;
  e.obs_dim = 29;
  e.act_dim = 8;
  e.nq = 15;
  e.nv = 14;
  e.goal_dim = 2;
  const ValidationReport report =
      ValidateDatasetFile(path, e, MakeReplayCheck("antmaze-umaze", 300));
  for (const std::string& p : report.problems) ADD_FAILURE() << p;
  EXPECT_TRUE(report.ok());
  if (std::system("/usr/bin/python3 -c 'import h5py' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "no h5py";
  const std::string script =
      "import h5py, numpy as np, sys\n"
      "f = h5py.File(sys.argv[1], 'r')\n"
      "want = {'observations': (np.float32, (1500, 29)), 'actions': (np.float32, (1500, 8)),\n"
      "  'rewards': (np.float32, (1500,)), 'terminals': (np.bool_, (1500,)),\n"
      "  'timeouts': (np.bool_, (1500,)), 'infos/goal': (np.float32, (1500, 2)),\n"
      "  'infos/qpos': (np.float32, (1500, 15)), 'infos/qvel': (np.float32, (1500, 14))}\n"
      "for k, (dt, shape) in want.items():\n"
      "  assert f[k].dtype == dt and f[k].shape == shape, (k, f[k].dtype, f[k].shape)\n"
      "o = f['observations'][:]; r = f['rewards'][:]\n"
      "g = (f.attrs.get('afbench_num_transitions'))\n"
      "assert np.array_equal(f['infos/qpos'][:], o[:, :15])\n"
      "assert int(f['timeouts'][:].sum()) == 12\n";
  WriteFileAtomic(dir_ + "/check.py", script);
  const std::string cmd =
      "/usr/bin/python3 " + dir_ + "/check.py " + path + " > " + dir_ + "/check.out 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << ReadFile(dir_ + "/check.out");
}

// The datasets report says how often the ant reached its target (the collection's success rate),
// from what the file recorded when it was made.
TEST_F(AntMazeRecipeTest, ReportGivesTheGoalReachingRate) {
  AntMazeStats st;
  const OfflineDataset d = MakeAntMazeDataset(Small("antmaze-umaze"), &st);
  const std::string cache = dir_ + "/report-cache";
  std::filesystem::create_directories(cache);
  WriteDataset(cache + "/" + FindTask("antmaze-umaze").d4rl_file, d);
  const char* old = std::getenv("AFBENCH_DATA");
  const std::string saved = old ? old : "";
  setenv("AFBENCH_DATA", cache.c_str(), 1);
  DatasetsReportOptions o;
  o.out = dir_ + "/report.md";
  o.tasks = {"antmaze-umaze"};
  WriteDatasetsReport(o);
  if (old) {
    setenv("AFBENCH_DATA", saved.c_str(), 1);
  } else {
    unsetenv("AFBENCH_DATA");
  }
  const std::string md = ReadFile(o.out);
  ASSERT_GT(st.episodes, 0);
  const std::string want = fmt::format(
      "{} recipe episodes; the ant reached its own target in {} ({:.1f}%) and visited the eval "
      "goal in {}",
      st.episodes, st.reached_target, 100.0 * st.reached_target / st.episodes,
      st.episodes_with_reward);
  EXPECT_NE(md.find(want), std::string::npos) << want << "\n" << md;
}

TEST_F(AntMazeRecipeTest, BadInputsFailWithOneLine) {
  AntMazeRecipe r = Small("maze2d-umaze");
  EXPECT_THROW(MakeAntMazeDataset(r), Error);
  r = Small("antmaze-umaze");
  r.policy = dir_ + "/missing.policy";
  try {
    MakeAntMazeDataset(r);
    FAIL() << "expected afb::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.policy"), std::string::npos) << e.what();
  }
}

// `behavior select` on an ant-goal run measures umaze success with the D4RL recipe and keeps
// the best snapshot (here: two snapshots of a 200-step run, two episodes each).
TEST_F(AntMazeRecipeTest, SelectKeepsTheSnapshotWithTheBestUmazeSuccess) {
  BehaviorTrainConfig t;
  t.env = "ant-goal";
  t.total_steps = 200;
  t.buffer_size = 256;  // room for one SB3 batch
  t.eval_every = 100;
  t.eval_episodes = 2;
  t.checkpoint_every = 100;
  t.out = dir_ + "/ant-goal-run";
  t.progress = ProgressBar::Mode::kNever;
  TrainBehavior(t);
  ExpertSelectConfig c;
  c.run = t.out;
  c.top = 5;
  c.episodes = 2;
  c.out = dir_ + "/selected/reacher.policy";
  const ExpertSelectResult r = SelectExpert(c);
  ASSERT_EQ(r.candidates.size(), 2u);  // only two snapshots exist
  double best = -1;
  for (const ExpertCandidate& k : r.candidates) {
    EXPECT_GE(k.success_rate, 0.0);
    EXPECT_LE(k.success_rate, 1.0);
    best = std::max(best, k.success_rate);
  }
  EXPECT_EQ(r.chosen.success_rate, best);
  // ties go to the better training evaluation: the first candidate
  if (r.candidates[0].success_rate == r.candidates[1].success_rate) {
    EXPECT_EQ(r.chosen.step, r.candidates[0].step);
  }
  EXPECT_GE(r.candidates[0].training_return, r.candidates[1].training_return);
  EXPECT_TRUE(r.training_finished);
  EXPECT_EQ(ReadFile(c.out),
            ReadFile(t.out + "/snapshots/step-" + std::to_string(r.chosen.step) + ".policy"));
  const nlohmann::json j = ReadPolicySidecar(c.out);
  EXPECT_EQ(j["umaze_eval"]["episodes"], 2);
  EXPECT_EQ(j["umaze_eval"]["success_rate"].get<double>(), best);
  EXPECT_EQ(j["umaze_eval"]["reached_target"].get<int>() / 2.0, best);
  EXPECT_EQ(j["label"], "goal reacher (antmaze datasets)");
  // the selected reacher drives the recipe like any reacher
  AntMazeRecipe small = Small("antmaze-umaze");
  small.policy = c.out;
  EXPECT_EQ(MakeAntMazeDataset(small).size, 1500);
}

}  // namespace
}  // namespace afb::data
