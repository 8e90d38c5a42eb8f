#include "datagen/antmaze_waypoints.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"

namespace afb::data {

using envs::Cell;

bool AntMazeWaypointDriver::FindNext(Cell robot, Cell target, Cell* next) const {
  if (robot == target) {
    *next = target;
    return true;
  }
  // level-by-level BFS from the target; a cell is marked visited when it is expanded and the
  // robot's cell is recognised before the wall check (it may be a wall cell), as in D4RL
  const int rows = layout_.rows(), cols = layout_.cols();
  std::vector<uint8_t> visited(static_cast<size_t>(rows) * cols, 0);
  std::vector<Cell> level{target}, next_level;
  const Cell kSteps[4] = {{0, -1}, {0, 1}, {1, 0}, {-1, 0}};  // left, right, down, up
  while (!level.empty()) {
    next_level.clear();
    for (const Cell c : level) {
      visited[c.row * cols + c.col] = 1;
      for (const Cell& s : kSteps) {
        const Cell n{c.row + s.row, c.col + s.col};
        if (n == robot) {
          *next = c;
          return true;
        }
        if (!layout_.InBounds(n) || layout_.IsWall(n) || visited[n.row * cols + n.col]) continue;
        next_level.push_back(n);
      }
    }
    level.swap(next_level);
  }
  return false;
}

Cell AntMazeWaypointDriver::NextCell(Cell robot, Cell target) const {
  Cell next;
  if (!FindNext(robot, target, &next))
    Fail("maze '{}': no path from ({},{}) to ({},{})", layout_.name(), robot.row, robot.col,
         target.row, target.col);
  return next;
}

Eigen::Vector2d AntMazeWaypointDriver::Waypoint(const Eigen::Vector2d& xy,
                                                const Eigen::Vector2d& target, Rng& rng) const {
  const Cell target_cell = envs::AntMazeCellAtD4rl(target);
  Cell next;
  if (!FindNext(envs::AntMazeCellAtD4rl(xy), target_cell, &next)) {
    // D4RL would raise here; we steer from the true cell instead
    next = layout_.NextCellToward(envs::AntMazeCellAt(layout_, xy),
                                  envs::AntMazeCellAt(layout_, target));
    if (next == envs::AntMazeCellAt(layout_, target)) return target;
  }
  if (next == target_cell) return target;
  Eigen::Vector2d w = envs::AntMazeCellCenter(layout_, next);
  w.x() += rng.Uniform(0.0, 0.25 * envs::kAntMazeScaling);
  w.y() += rng.Uniform(0.0, 0.25 * envs::kAntMazeScaling);
  return w;
}

Eigen::Vector2d GoalDirection(const Eigen::Vector2d& xy, const Eigen::Vector2d& waypoint) {
  const Eigen::Vector2d d = waypoint - xy;
  const double norm = d.norm();
  if (!(norm > 0.0)) return Eigen::Vector2d::Zero();
  return d * (10.0 / norm);
}

Eigen::Vector2d SampleAntMazeGoal(const envs::MazeLayout& layout, const std::vector<Cell>& cells,
                                  Rng& rng) {
  AFB_CHECK(!cells.empty(), "maze '{}': no cells to draw goals from", layout.name());
  const Cell c = cells[rng.UniformInt(cells.size())];
  Eigen::Vector2d xy = envs::AntMazeCellCenter(layout, c);
  const double q = 0.25 * envs::kAntMazeScaling;
  xy.x() += rng.Uniform(0.0, q);
  xy.y() += rng.Uniform(0.0, q);
  xy.x() += rng.Uniform(0.0, 0.5) * q;
  xy.y() += rng.Uniform(0.0, 0.5) * q;
  return {std::max(xy.x(), 0.0), std::max(xy.y(), 0.0)};
}

void RelabelAntMazeRewards(const std::vector<float>& observations, int obs_dim, int64_t n,
                           const Eigen::Vector2d& goal, std::vector<float>* rewards,
                           std::vector<uint8_t>* terminals) {
  AFB_CHECK_GE(obs_dim, 2, "antmaze observations");
  AFB_CHECK_EQ(static_cast<int64_t>(observations.size()), obs_dim * n, "observations size");
  rewards->assign(n, 0.0f);
  terminals->assign(n, 0);
  for (int64_t t = 0; t + 1 < n; ++t) {
    const float* o = observations.data() + (t + 1) * obs_dim;
    const double dx = static_cast<double>(o[0]) - goal.x();
    const double dy = static_cast<double>(o[1]) - goal.y();
    const bool hit = std::sqrt(dx * dx + dy * dy) <= 0.5;
    (*rewards)[t] = hit ? 1.0f : 0.0f;
    (*terminals)[t] = hit ? 1 : 0;
  }
}

}  // namespace afb::data
