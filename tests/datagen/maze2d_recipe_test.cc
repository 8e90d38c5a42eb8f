#include "datagen/maze2d_recipe.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "datagen/maze2d_controller.h"
#include "datasets/inspect.h"
#include "datasets/replay_check.h"
#include "envs/env.h"
#include "envs/maze_layout.h"

namespace afb::data {
namespace {

TEST(Maze2dControllerTest, GridPathIsAShortestPath) {
  for (const char* size : {"umaze", "medium", "large"}) {
    const envs::MazeLayout& layout = envs::Maze2dLayout(size);
    const auto& cells = layout.open_cells();
    for (const envs::Cell& from : cells)
      for (const envs::Cell& to : {cells.front(), cells.back(), layout.goal()}) {
        const auto path = GridPath(layout.grid(), {from.row, from.col}, {to.row, to.col});
        const auto bfs = layout.ShortestPath(from, to);
        ASSERT_EQ(path.size() + 1, bfs.size()) << size << " from " << from.row << "," << from.col;
        if (!path.empty()) {
          EXPECT_EQ(path.back(), (std::array<int, 2>{to.row, to.col}));
        }
      }
  }
}

// The PD waypoint controller brings the ball to random targets in every maze, without resets.
TEST(Maze2dControllerTest, ReachesRandomTargetsInAllMazes) {
  for (const char* size : {"umaze", "medium", "large"}) {
    const envs::MazeLayout& layout = envs::Maze2dLayout(size);
    envs::EnvOptions options;
    options.max_episode_steps = std::numeric_limits<int>::max();
    envs::BatchedEnv env(std::string("maze2d-") + size, 1, options);
    envs::StepBatch batch = env.MakeBatch();
    env.Reset(11, &batch);
    Maze2dWaypointController controller(layout.grid());
    Rng rng(3);
    Eigen::MatrixXf action(2, 1);
    for (int target = 0; target < 15; ++target) {
      const envs::Cell c = layout.open_cells()[rng.UniformInt(layout.open_cells().size())];
      const Vec2 goal{c.row + rng.Uniform(-0.1, 0.1), c.col + rng.Uniform(-0.1, 0.1)};
      bool solved = false;
      int steps = 0;
      for (; steps < 3000 && !solved; ++steps) {
        const float* o = batch.obs.data();
        const auto a = controller.Act({o[0], o[1]}, {o[2], o[3]}, goal, rng, &solved);
        action << static_cast<float>(a[0]), static_cast<float>(a[1]);
        if (!solved) env.Step(action, &batch);
      }
      ASSERT_TRUE(solved) << size << " target " << target << " (" << goal[0] << ", " << goal[1]
                          << ") not reached; ball at " << batch.obs(0, 0) << ", "
                          << batch.obs(1, 0);
      EXPECT_LT(std::hypot(batch.obs(0, 0) - c.row, batch.obs(1, 0) - c.col), 0.1 + 1e-6);
    }
    EXPECT_EQ(batch.diverged(0), 0);
  }
}

TEST(Maze2dRecipeTest, SmallDatasetFollowsTheRecipeAndValidates) {
  Maze2dRecipe r;
  r.task = FindTask("maze2d-umaze");
  r.size = 6000;
  r.num_envs = 8;
  r.seed = 4;
  r.threads = 1;
  r.progress = ProgressBar::Mode::kNever;
  const OfflineDataset d = MakeMaze2dDataset(r);
  ASSERT_EQ(d.size, 6000);
  // Terminals all 0; each env's segment ends with a timeout; rewards from the current obs.
  const Eigen::Vector2d goal = envs::Maze2dCellPoint(envs::Maze2dLayout("umaze").goal());
  int64_t timeouts = 0, rewarded = 0;
  for (int64_t k = 0; k < d.size; ++k) {
    EXPECT_EQ(d.terminals[k], 0);
    timeouts += d.timeouts[k];
    const double dist =
        std::hypot(d.observations[4 * k] - goal[0], d.observations[4 * k + 1] - goal[1]);
    EXPECT_EQ(d.rewards[k], dist <= 0.5 ? 1.0f : 0.0f) << k;
    rewarded += d.rewards[k] > 0;
    for (int j = 0; j < 2; ++j) EXPECT_EQ(d.qpos[2 * k + j], d.observations[4 * k + j]);
  }
  for (int i = 1; i <= 8; ++i) EXPECT_EQ(d.timeouts[6000 * i / 8 - 1], 1) << "segment " << i;
  EXPECT_GT(timeouts, 8 + 20);  // targets were solved along the way
  EXPECT_GT(rewarded, 0);
  // Within a segment, consecutive observations are one env step apart (no resets).
  for (int64_t k = 0; k + 1 < 750; ++k)
    EXPECT_LT(std::abs(d.observations[4 * (k + 1)] - d.observations[4 * k]), 0.1) << k;

  const std::string path = ::testing::TempDir() + "afb_maze2d_small.hdf5";
  WriteDataset(path, d);
  DatasetExpectations expect{4, 2, 2, 2, 2};
  const ValidationReport report =
      ValidateDatasetFile(path, expect, MakeReplayCheck("maze2d-umaze", 500));
  EXPECT_TRUE(report.ok()) << (report.problems.empty() ? "" : report.problems[0]);
  std::filesystem::remove(path);
}

TEST(Maze2dRecipeTest, SameSeedSameDataAtAnyThreadCount) {
  Maze2dRecipe r;
  r.task = FindTask("maze2d-medium");
  r.size = 4000;
  r.num_envs = 16;
  r.threads = 1;
  r.progress = ProgressBar::Mode::kNever;
  const uint64_t h1 = ContentHash(MakeMaze2dDataset(r));
  r.threads = 2;
  EXPECT_EQ(ContentHash(MakeMaze2dDataset(r)), h1);
  r.seed = 1;
  EXPECT_NE(ContentHash(MakeMaze2dDataset(r)), h1);
}

TEST(Maze2dRecipeTest, NonMazeTaskIsRejected) {
  Maze2dRecipe r;
  r.task = FindTask("hopper-medium");
  EXPECT_THROW(MakeMaze2dDataset(r), Error);
  EXPECT_EQ(Maze2dDefaultSize("maze2d-large"), 4000000);
}

}  // namespace
}  // namespace afb::data
