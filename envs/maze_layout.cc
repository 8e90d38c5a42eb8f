// Maze grids (D4RL pointmaze/maze_model.py, locomotion/maze_env.py) and their world frames.
#include "envs/maze_layout.h"

#include <cmath>
#include <deque>

#include "core/error.h"

namespace afb::envs {

MazeLayout::MazeLayout(std::string name, std::vector<std::string> rows)
    : name_(std::move(name)), grid_(std::move(rows)) {
  // validate the grid
  AFB_CHECK(!grid_.empty() && !grid_[0].empty(), "maze '{}' is empty", name_);
  bool has_start = false;
  for (int r = 0; r < this->rows(); ++r) {
    AFB_CHECK_EQ(grid_[r].size(), grid_[0].size(), "maze '{}' row {} has a different width", name_,
                 r);
    for (int c = 0; c < cols(); ++c) {
      const char t = grid_[r][c];
      AFB_CHECK(t == '#' || t == 'O' || t == 'G' || t == 'R',
                "maze '{}' cell ({},{}) has unknown tile '{}'", name_, r, c, t);
      // collect cell lists in row-major order
      if (t == '#') continue;
      open_cells_.push_back({r, c});
      if (t == 'G') goal_cells_.push_back({r, c});
      if (t == 'O' || t == 'R') empty_cells_.push_back({r, c});
      if (t == 'R') {
        AFB_CHECK(!has_start, "maze '{}' has more than one 'R' cell", name_);
        start_ = {r, c};
        has_start = true;
      }
    }
  }
}

bool MazeLayout::InBounds(Cell c) const {
  return c.row >= 0 && c.row < rows() && c.col >= 0 && c.col < cols();
}

Cell MazeLayout::goal() const {
  AFB_CHECK(!goal_cells_.empty(), "maze '{}' has no goal cell", name_);
  return goal_cells_[0];
}

std::vector<Cell> MazeLayout::ShortestPath(Cell from, Cell to) const {
  if (IsWall(from) || IsWall(to)) return {};
  // breadth-first distances from the target
  const int n = rows() * cols();
  std::vector<int> dist(n, -1);
  auto index = [this](Cell c) { return c.row * cols() + c.col; };
  const Cell kSteps[4] = {{0, -1}, {0, 1}, {1, 0}, {-1, 0}};  // left, right, down, up
  std::deque<Cell> queue{to};
  dist[index(to)] = 0;
  while (!queue.empty()) {
    const Cell c = queue.front();
    queue.pop_front();
    for (const Cell& s : kSteps) {
      const Cell nb{c.row + s.row, c.col + s.col};
      if (IsWall(nb) || dist[index(nb)] >= 0) continue;
      dist[index(nb)] = dist[index(c)] + 1;
      queue.push_back(nb);
    }
  }
  if (dist[index(from)] < 0) return {};
  // walk downhill from the start
  std::vector<Cell> path{from};
  Cell c = from;
  while (!(c == to)) {
    for (const Cell& s : kSteps) {
      const Cell nb{c.row + s.row, c.col + s.col};
      if (!IsWall(nb) && dist[index(nb)] == dist[index(c)] - 1) {
        c = nb;
        break;
      }
    }
    path.push_back(c);
  }
  return path;
}

Cell MazeLayout::NextCellToward(Cell from, Cell to) const {
  const std::vector<Cell> path = ShortestPath(from, to);
  if (path.empty())
    Fail("maze '{}': no path from ({},{}) to ({},{})", name_, from.row, from.col, to.row, to.col);
  return path.size() > 1 ? path[1] : path[0];
}

namespace {

const MazeLayout& Pick(const std::string& size, const MazeLayout& umaze, const MazeLayout& medium,
                       const MazeLayout& large, const char* what) {
  if (size == "umaze") return umaze;
  if (size == "medium") return medium;
  if (size == "large") return large;
  Fail("unknown {} size '{}' (known: umaze, medium, large)", what, size);
}

}  // namespace

const MazeLayout& Maze2dLayout(const std::string& size) {
  static const MazeLayout umaze("maze2d-umaze", {
                                                    "#####",
                                                    "#GOO#",
                                                    "###O#",
                                                    "#OOO#",
                                                    "#####",
                                                });
  static const MazeLayout medium("maze2d-medium", {
                                                      "########",
                                                      "#OO##OO#",
                                                      "#OO#OOO#",
                                                      "##OOO###",
                                                      "#OO#OOO#",
                                                      "#O#OO#O#",
                                                      "#OOO#OG#",
                                                      "########",
                                                  });
  static const MazeLayout large("maze2d-large", {
                                                    "############",
                                                    "#OOOO#OOOOO#",
                                                    "#O##O#O#O#O#",
                                                    "#OOOOOO#OOO#",
                                                    "#O####O###O#",
                                                    "#OO#O#OOOOO#",
                                                    "##O#O#O#O###",
                                                    "#OO#OOO#OGO#",
                                                    "############",
                                                });
  return Pick(size, umaze, medium, large, "maze2d");
}

const MazeLayout& AntMazeLayout(const std::string& size) {
  static const MazeLayout umaze("antmaze-umaze", {
                                                     "#####",
                                                     "#ROO#",
                                                     "###O#",
                                                     "#GOO#",
                                                     "#####",
                                                 });
  static const MazeLayout medium("antmaze-medium", {
                                                       "########",
                                                       "#RO##OO#",
                                                       "#OO#OOO#",
                                                       "##OOO###",
                                                       "#OO#OOO#",
                                                       "#O#OO#O#",
                                                       "#OOO#OG#",
                                                       "########",
                                                   });
  static const MazeLayout large("antmaze-large", {
                                                     "############",
                                                     "#ROOO#OOOOO#",
                                                     "#O##O#O#O#O#",
                                                     "#OOOOOO#OOO#",
                                                     "#O####O###O#",
                                                     "#OO#O#OOOOO#",
                                                     "##O#O#O#O###",
                                                     "#OO#OOO#OGO#",
                                                     "############",
                                                 });
  return Pick(size, umaze, medium, large, "antmaze");
}

const MazeLayout& AntMazeDataLayout(const std::string& size) {
  static const MazeLayout medium("antmaze-medium-data", {
                                                            "########",
                                                            "#RO##OO#",
                                                            "#OO#OOG#",
                                                            "##OOO###",
                                                            "#OO#OOO#",
                                                            "#G#OO#O#",
                                                            "#OOO#GO#",
                                                            "########",
                                                        });
  static const MazeLayout large("antmaze-large-data", {
                                                          "############",
                                                          "#ROOO#GOOOO#",
                                                          "#O##O#O#O#O#",
                                                          "#OOOOGO#OOG#",
                                                          "#O####O###O#",
                                                          "#OG#O#OOOOO#",
                                                          "##O#O#O#O###",
                                                          "#OO#GOG#OGO#",
                                                          "############",
                                                      });
  // the umaze data map is the eval map
  return Pick(size, AntMazeLayout("umaze"), medium, large, "antmaze");
}

Eigen::Vector2d Maze2dCellPoint(Cell c) { return {double(c.row), double(c.col)}; }

Eigen::Vector2d Maze2dCellCenter(Cell c) {
  return {c.row + 1.0 - kMaze2dBodyOffset, c.col + 1.0 - kMaze2dBodyOffset};
}

Cell Maze2dCellAt(const Eigen::Vector2d& qpos_xy) {
  // world = qpos + 1.2; wall (r,c) spans world [r+0.5, r+1.5)
  const double wx = qpos_xy.x() + kMaze2dBodyOffset, wy = qpos_xy.y() + kMaze2dBodyOffset;
  return {static_cast<int>(std::floor(wx - 0.5)), static_cast<int>(std::floor(wy - 0.5))};
}

Eigen::Vector2d AntMazeCellCenter(const MazeLayout& layout, Cell c) {
  const Cell s = layout.start();
  return {kAntMazeScaling * (c.col - s.col), kAntMazeScaling * (c.row - s.row)};
}

Cell AntMazeCellAt(const MazeLayout& layout, const Eigen::Vector2d& xy) {
  const Cell s = layout.start();
  return {static_cast<int>(std::floor(xy.y() / kAntMazeScaling + 0.5)) + s.row,
          static_cast<int>(std::floor(xy.x() / kAntMazeScaling + 0.5)) + s.col};
}

Cell AntMazeCellAtD4rl(const Eigen::Vector2d& xy) {
  const double x = std::max(xy.x(), 1e-4), y = std::max(xy.y(), 1e-4);
  return {static_cast<int>(1 + y / kAntMazeScaling), static_cast<int>(1 + x / kAntMazeScaling)};
}

}  // namespace afb::envs
