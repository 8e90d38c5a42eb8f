// The D4RL maze2d behaviour policy: Q-iteration on the maze grid gives a cell path to the
// target, the path becomes noisy waypoints, and a PD controller drives the ball through them
// (facts.md §2.5; D4RL scripts/generation/generate_maze2d_datasets.py, waypoint_controller.py).
//
// Coordinates are maze2d qpos: x is the maze row, y the column, and cell (r, c) is the point
// (r, c) (the walls sit 0.2 off these points, as in D4RL's model).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/rng.h"

namespace afb::data {

using Vec2 = std::array<double, 2>;

// Greedy path over the grid by tabular Q-iteration (reward 1 at the target cell, discount
// 0.99, 50 iterations, moves stay/up/down/left/right, walls block). Returns the cells visited
// after `start`, ending at `target`; empty if start == target. Throws if unreachable.
std::vector<std::array<int, 2>> GridPath(const std::vector<std::string>& layout,
                                         std::array<int, 2> start, std::array<int, 2> target);

class Maze2dWaypointController {
 public:
  // layout: rows of '#' (wall) and free characters ('O', 'G').
  explicit Maze2dWaypointController(std::vector<std::string> layout, double solve_thresh = 0.1,
                                    double p_gain = 10.0, double d_gain = -1.0);

  // Action in [-1, 1]^2 toward `target`, and whether the target is solved (within
  // solve_thresh and nearly still). A new target replans; the waypoint noise draws from rng.
  std::array<double, 2> Act(const Vec2& position, const Vec2& velocity, const Vec2& target,
                            Rng& rng, bool* solved);

  const std::vector<Vec2>& waypoints() const { return waypoints_; }

 private:
  void Replan(const Vec2& position, const Vec2& target, Rng& rng);

  std::vector<std::string> layout_;
  double solve_thresh_, p_gain_, d_gain_;
  static constexpr double kVelThresh = 0.1;
  bool has_target_ = false;
  std::array<int, 2> target_cell_{};
  Vec2 target_{};
  std::vector<Vec2> waypoints_;
  size_t waypoint_idx_ = 0;
  Vec2 prev_position_{};
};

}  // namespace afb::data
