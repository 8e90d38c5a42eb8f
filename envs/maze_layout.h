// Maze layouts for maze2d and antmaze: the one place the grids live.
//
// A layout is a grid of rows (row 0 at the top as D4RL prints it): '#' wall, 'O' free,
// 'G' goal, 'R' robot start (antmaze). maze2d and antmaze place the same grid in different
// world frames; the conversion functions below are the only place those frames are spelled out.
//
//   maze2d  (D4RL pointmaze/maze_model.py): obs/qpos x <-> ROW, y <-> COLUMN. Wall (r,c) is a box
//           centered at world (r+1, c+1); the ball body sits at world (1.2, 1.2), so
//           qpos = world - 1.2 and cell (r,c) covers qpos [r-0.7, r+0.3] x [c-0.7, c+0.3].
//           D4RL resets and targets use the "cell point" qpos = (r, c) (0.2 off the center).
//   antmaze (D4RL locomotion/maze_env.py): world x <-> COLUMN, y <-> ROW, cells 4 x 4 m, shifted
//           so the 'R' cell center is the origin: center(r,c) = (4c - 4c_R, 4r - 4r_R).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace afb::envs {

struct Cell {
  int row = 0;
  int col = 0;
  bool operator==(const Cell&) const = default;
};

class MazeLayout {
 public:
  // rows: equal-length strings over {'#','O','G','R'}; throws afb::Error if malformed.
  MazeLayout(std::string name, std::vector<std::string> rows);

  const std::string& name() const { return name_; }
  int rows() const { return static_cast<int>(grid_.size()); }
  int cols() const { return static_cast<int>(grid_[0].size()); }
  char At(Cell c) const { return grid_[c.row][c.col]; }
  bool InBounds(Cell c) const;
  bool IsWall(Cell c) const { return !InBounds(c) || At(c) == '#'; }
  const std::vector<std::string>& grid() const { return grid_; }

  // Non-wall cells in row-major order (includes 'G' and 'R' cells).
  const std::vector<Cell>& open_cells() const { return open_cells_; }
  // 'O' and 'R' cells only, row-major (D4RL maze2d reset_locations / antmaze free starts).
  const std::vector<Cell>& empty_cells() const { return empty_cells_; }
  // 'G' cells, row-major (the eval maps have exactly one).
  const std::vector<Cell>& goal_cells() const { return goal_cells_; }
  // The first goal cell; throws if the layout has none.
  Cell goal() const;
  // The 'R' cell, or (1,1) when the layout has none (maze2d grids).
  Cell start() const { return start_; }

  // Shortest 4-connected path over open cells from `from` to `to`, both ends included; empty
  // if unreachable. Ties are broken in the order left, right, down, up (as D4RL's BFS).
  std::vector<Cell> ShortestPath(Cell from, Cell to) const;
  // The next cell on a shortest path from `from` to `to` (`to` itself when already there).
  // Throws afb::Error when no path exists.
  Cell NextCellToward(Cell from, Cell to) const;

 private:
  std::string name_;
  std::vector<std::string> grid_;  // (rows) strings of (cols) chars
  std::vector<Cell> open_cells_, empty_cells_, goal_cells_;
  Cell start_{1, 1};
};

// maze2d grids (D4RL U_MAZE, MEDIUM_MAZE, LARGE_MAZE): size = "umaze" | "medium" | "large".
const MazeLayout& Maze2dLayout(const std::string& size);
// antmaze eval grids with a single goal (D4RL U_MAZE_TEST, BIG_MAZE_TEST, HARDEST_MAZE_TEST).
const MazeLayout& AntMazeLayout(const std::string& size);
// antmaze data-generation grids (D4RL U_MAZE, BIG_MAZE, HARDEST_MAZE: several 'G' cells).
const MazeLayout& AntMazeDataLayout(const std::string& size);

// --- maze2d frame (obs/qpos coordinates; see the header comment) ---
constexpr double kMaze2dBodyOffset = 1.2;  // world = qpos + 1.2
// D4RL's reset/target point of a cell: qpos (row, col).
Eigen::Vector2d Maze2dCellPoint(Cell c);
// Geometric center of a cell in qpos coordinates: (row - 0.2, col - 0.2).
Eigen::Vector2d Maze2dCellCenter(Cell c);
// The cell containing a qpos point (true wall geometry: floor(x + 0.7), floor(y + 0.7)).
// D4RL's waypoint controller instead rounds (round(x), round(y)); use Maze2dCellPoint's inverse
// std::lround if you need its exact behaviour.
Cell Maze2dCellAt(const Eigen::Vector2d& qpos_xy);

// --- antmaze frame (world xy; the ant's qpos[0:2]) ---
constexpr double kAntMazeScaling = 4.0;  // cell size in metres
constexpr double kAntMazeHeight = 0.5;   // wall height = 0.5 * scaling
// Center of a cell in world xy.
Eigen::Vector2d AntMazeCellCenter(const MazeLayout& layout, Cell c);
// The cell containing a world point (true geometry).
Cell AntMazeCellAt(const MazeLayout& layout, const Eigen::Vector2d& xy);
// D4RL's _xy_to_rowcol, kept for replicating its waypoint controller: (int(1 + y/4),
// int(1 + x/4)) after clamping xy at 1e-4. It is half a cell off the true geometry.
Cell AntMazeCellAtD4rl(const Eigen::Vector2d& xy);

}  // namespace afb::envs
