#include "datagen/maze2d_controller.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace afb::data {
namespace {

constexpr int kMoves[5][2] = {{0, 0}, {-1, 0}, {1, 0}, {0, -1}, {0, 1}};

bool Free(const std::vector<std::string>& layout, int r, int c) {
  return r >= 0 && r < static_cast<int>(layout.size()) && c >= 0 &&
         c < static_cast<int>(layout[r].size()) && layout[r][c] != '#';
}

std::array<int, 2> Gridify(const Vec2& p) {
  return {static_cast<int>(std::lround(p[0])), static_cast<int>(std::lround(p[1]))};
}

double Norm(double x, double y) { return std::sqrt(x * x + y * y); }

}  // namespace

std::vector<std::array<int, 2>> GridPath(const std::vector<std::string>& layout,
                                         std::array<int, 2> start, std::array<int, 2> target) {
  const int rows = static_cast<int>(layout.size());
  AFB_CHECK_GT(rows, 0);
  const int cols = static_cast<int>(layout[0].size());
  AFB_CHECK(Free(layout, start[0], start[1]), "start cell ({}, {}) is a wall or outside", start[0],
            start[1]);
  AFB_CHECK(Free(layout, target[0], target[1]), "target cell ({}, {}) is a wall or outside",
            target[0], target[1]);
  // Q-iteration: Q(s, a) = R(s) + γ V(next(s, a)), V = max_a Q; R = 1 at the target.
  const int n = rows * cols;
  auto next = [&](int s, int a) {
    const int r = s / cols + kMoves[a][0], c = s % cols + kMoves[a][1];
    return Free(layout, r, c) ? r * cols + c : s;
  };
  const int goal = target[0] * cols + target[1];
  std::vector<double> v(n, 0.0), q(n * 5, 0.0);
  for (int it = 0; it < 50; ++it) {
    for (int s = 0; s < n; ++s) {
      const double reward = s == goal ? 1.0 : 0.0;
      for (int a = 0; a < 5; ++a) q[s * 5 + a] = reward + 0.99 * v[next(s, a)];
    }
    for (int s = 0; s < n; ++s) v[s] = *std::max_element(&q[s * 5], &q[s * 5 + 5]);
  }
  // Greedy rollout (first maximum wins), at most 100 moves as in D4RL.
  std::vector<std::array<int, 2>> path;
  int s = start[0] * cols + start[1];
  for (int t = 0; t < 100 && s != goal; ++t) {
    const int a = static_cast<int>(std::max_element(&q[s * 5], &q[s * 5 + 5]) - &q[s * 5]);
    const int ns = next(s, a);
    AFB_CHECK(ns != s, "maze target ({}, {}) is not reachable from ({}, {})", target[0], target[1],
              start[0], start[1]);
    s = ns;
    path.push_back({s / cols, s % cols});
  }
  AFB_CHECK_EQ(s, goal, "no path within 100 moves");
  return path;
}

Maze2dWaypointController::Maze2dWaypointController(std::vector<std::string> layout,
                                                   double solve_thresh, double p_gain,
                                                   double d_gain)
    : layout_(std::move(layout)), solve_thresh_(solve_thresh), p_gain_(p_gain), d_gain_(d_gain) {}

void Maze2dWaypointController::Replan(const Vec2& position, const Vec2& target, Rng& rng) {
  target_cell_ = Gridify(target);
  target_ = {static_cast<double>(target_cell_[0]), static_cast<double>(target_cell_[1])};
  has_target_ = true;
  waypoints_.clear();
  waypoint_idx_ = 0;
  for (const auto& cell : GridPath(layout_, Gridify(position), target_cell_)) {
    Vec2 w{static_cast<double>(cell[0]), static_cast<double>(cell[1])};
    if (cell != target_cell_) {
      w[0] -= 0.2 * rng.Uniform();
      w[1] -= 0.2 * rng.Uniform();
    }
    waypoints_.push_back(w);
  }
  // Already in the target cell: the target itself is the only waypoint.
  if (waypoints_.empty()) waypoints_.push_back(target_);
  prev_position_ = {static_cast<double>(Gridify(position)[0]),
                    static_cast<double>(Gridify(position)[1])};
}

std::array<double, 2> Maze2dWaypointController::Act(const Vec2& position, const Vec2& velocity,
                                                    const Vec2& target, Rng& rng, bool* solved) {
  // A new target (by grid cell, as D4RL compares gridified targets) replans the path.
  if (!has_target_ || Gridify(target) != target_cell_) Replan(position, target, rng);

  const double dist = Norm(position[0] - target_[0], position[1] - target_[1]);
  const double moved = Norm(prev_position_[0] - position[0], prev_position_[1] - position[1]);
  const bool not_solved = dist >= solve_thresh_ || moved >= kVelThresh;
  const Vec2 aim = not_solved ? waypoints_[waypoint_idx_] : target_;

  // PD control toward the current waypoint.
  std::array<double, 2> action;
  for (int k = 0; k < 2; ++k)
    action[k] = std::clamp(p_gain_ * (aim[k] - position[k]) + d_gain_ * velocity[k], -1.0, 1.0);

  // Advance to the next waypoint once this one is reached and the ball is slow.
  const double to_aim = Norm(position[0] - aim[0], position[1] - aim[1]);
  if (not_solved && to_aim < solve_thresh_ && moved < kVelThresh &&
      waypoint_idx_ + 1 < waypoints_.size())
    ++waypoint_idx_;
  prev_position_ = position;
  *solved = !not_solved;
  return action;
}

}  // namespace afb::data
