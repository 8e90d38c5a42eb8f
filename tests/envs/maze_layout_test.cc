#include "envs/maze_layout.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace afb::envs {
namespace {

TEST(MazeLayoutTest, Maze2dGoalsAndSizes) {
  // facts.md 3.5: goals umaze (1,1), medium (6,6), large (7,9)
  EXPECT_EQ(Maze2dLayout("umaze").goal(), (Cell{1, 1}));
  EXPECT_EQ(Maze2dLayout("medium").goal(), (Cell{6, 6}));
  EXPECT_EQ(Maze2dLayout("large").goal(), (Cell{7, 9}));
  EXPECT_EQ(Maze2dLayout("large").rows(), 9);
  EXPECT_EQ(Maze2dLayout("large").cols(), 12);
  EXPECT_THROW(Maze2dLayout("tiny"), Error);
}

TEST(MazeLayoutTest, AntMazeStartAndGoal) {
  // facts.md 3.6: R at (1,1); goals umaze (3,1), medium (6,6), large (7,9)
  for (const char* size : {"umaze", "medium", "large"})
    EXPECT_EQ(AntMazeLayout(size).start(), (Cell{1, 1})) << size;
  EXPECT_EQ(AntMazeLayout("umaze").goal(), (Cell{3, 1}));
  EXPECT_EQ(AntMazeLayout("medium").goal(), (Cell{6, 6}));
  EXPECT_EQ(AntMazeLayout("large").goal(), (Cell{7, 9}));
  EXPECT_EQ(AntMazeDataLayout("medium").goal_cells().size(), 3u);
  EXPECT_EQ(AntMazeDataLayout("large").goal_cells().size(), 7u);
  // the same walls as maze2d
  for (const char* size : {"umaze", "medium", "large"}) {
    const MazeLayout& a = AntMazeLayout(size);
    const MazeLayout& m = Maze2dLayout(size);
    for (int r = 0; r < a.rows(); ++r)
      for (int c = 0; c < a.cols(); ++c)
        EXPECT_EQ(a.IsWall({r, c}), m.IsWall({r, c})) << size << " " << r << "," << c;
  }
}

TEST(MazeLayoutTest, CoordinateConversions) {
  // maze2d: cell point (r, c) lies in cell (r, c); the center is 0.2 lower
  for (const Cell& c : Maze2dLayout("large").open_cells()) {
    EXPECT_EQ(Maze2dCellAt(Maze2dCellPoint(c)), c);
    EXPECT_EQ(Maze2dCellAt(Maze2dCellCenter(c)), c);
  }
  EXPECT_EQ(Maze2dCellAt({1.29, -0.69}), (Cell{1, 0}));
  EXPECT_EQ(Maze2dCellAt({1.31, 0.31}), (Cell{2, 1}));
  // antmaze: start center at origin, cells 4 m, x <-> column
  const MazeLayout& u = AntMazeLayout("umaze");
  EXPECT_EQ(AntMazeCellCenter(u, {1, 1}), Eigen::Vector2d(0, 0));
  EXPECT_EQ(AntMazeCellCenter(u, {3, 1}), Eigen::Vector2d(0, 8));
  EXPECT_EQ(AntMazeCellCenter(u, {1, 3}), Eigen::Vector2d(8, 0));
  for (const Cell& c : AntMazeLayout("large").open_cells())
    EXPECT_EQ(AntMazeCellAt(AntMazeLayout("large"), AntMazeCellCenter(AntMazeLayout("large"), c)),
              c);
  EXPECT_EQ(AntMazeCellAt(u, {1.9, 6.1}), (Cell{3, 1}));
  EXPECT_EQ(AntMazeCellAtD4rl({0.5, 8.5}), (Cell{3, 1}));
}

TEST(MazeLayoutTest, ShortestPath) {
  const MazeLayout& u = Maze2dLayout("umaze");
  const std::vector<Cell> path = u.ShortestPath({3, 1}, {1, 1});
  const std::vector<Cell> expected = {{3, 1}, {3, 2}, {3, 3}, {2, 3}, {1, 3}, {1, 2}, {1, 1}};
  EXPECT_EQ(path, expected);
  EXPECT_EQ(u.NextCellToward({3, 1}, {1, 1}), (Cell{3, 2}));
  EXPECT_EQ(u.NextCellToward({1, 1}, {1, 1}), (Cell{1, 1}));
  EXPECT_TRUE(u.ShortestPath({0, 0}, {1, 1}).empty());
  EXPECT_THROW(u.NextCellToward({0, 0}, {1, 1}), Error);
  // every open cell of the large maze reaches the goal
  const MazeLayout& l = Maze2dLayout("large");
  for (const Cell& c : l.open_cells()) EXPECT_FALSE(l.ShortestPath(c, l.goal()).empty());
}

TEST(MazeLayoutTest, RejectsMalformed) {
  EXPECT_THROW(MazeLayout("bad", {"###", "#X#", "###"}), Error);
  EXPECT_THROW(MazeLayout("bad", {"###", "##", "###"}), Error);
}

}  // namespace
}  // namespace afb::envs
