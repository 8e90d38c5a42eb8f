// The antmaze data-collection driver of D4RL (d4rl/locomotion/maze_env.py
// create_navigation_policy, goal_sampler; scripts/generation/generate_ant_maze_datasets.py;
// facts.md §2.5, §3.6), in antmaze world coordinates (x <-> column, y <-> row, 4 m cells, the
// 'R' cell center at the origin).
//
// Every step: the robot's cell and the target's cell by D4RL's _xy_to_rowcol (half a cell off
// the true geometry, kept as D4RL had it: envs::AntMazeCellAtD4rl); the next cell by D4RL's BFS
// from the target (ties left, right, down, up; the robot's cell may be a wall cell, as D4RL's
// mapping allows); the waypoint = the target itself when that next cell is the target's cell,
// else the next cell's center + U(0, 1) per axis, drawn anew every step. The goal reacher is fed
// (waypoint - xy) rescaled to norm 10.
#pragma once

#include <Eigen/Core>

#include "core/rng.h"
#include "envs/maze_layout.h"

namespace afb::data {

class AntMazeWaypointDriver {
 public:
  explicit AntMazeWaypointDriver(const envs::MazeLayout& layout) : layout_(layout) {}

  // D4RL's _get_best_next_rowcol: `target` if robot == target, else the first cell (BFS from the
  // target over open cells, neighbours left, right, down, up) that neighbours `robot`. If D4RL's
  // BFS finds none (a wall cell boxed in by walls), the true cell of the robot is not known
  // here, so this throws afb::Error; Waypoint() falls back to the true cell instead.
  envs::Cell NextCell(envs::Cell robot, envs::Cell target) const;

  // The waypoint for a robot at `xy` heading to `target` (both world xy). Draws 2 uniforms from
  // rng unless the waypoint is the target itself.
  Eigen::Vector2d Waypoint(const Eigen::Vector2d& xy, const Eigen::Vector2d& target,
                           Rng& rng) const;

  const envs::MazeLayout& layout() const { return layout_; }

 private:
  bool FindNext(envs::Cell robot, envs::Cell target, envs::Cell* next) const;

  const envs::MazeLayout& layout_;
};

// (waypoint - xy) rescaled to norm 10 (D4RL: "normalize the norm of the relative goals to
// in-distribution values"); (0, 0) if the two points coincide.
Eigen::Vector2d GoalDirection(const Eigen::Vector2d& xy, const Eigen::Vector2d& waypoint);

// D4RL's goal_sampler over `cells` of `layout`: a uniform cell, its center + U(0, 1) + U(0, 0.5)
// per axis (4 m cells), clamped at >= 0.
Eigen::Vector2d SampleAntMazeGoal(const envs::MazeLayout& layout,
                                  const std::vector<envs::Cell>& cells, Rng& rng);

// D4RL-v0 relabelling (scripts/generation/relabel_antmaze_rewards.py): for t < N - 1,
// rewards[t] = terminals[t] = 1[||observations[t + 1][:2] - goal|| <= 0.5] (the next ROW, also
// across episode ends, as D4RL computed it); the last entry is 0. observations (obs_dim x N).
void RelabelAntMazeRewards(const std::vector<float>& observations, int obs_dim, int64_t n,
                           const Eigen::Vector2d& goal, std::vector<float>* rewards,
                           std::vector<uint8_t>* terminals);

}  // namespace afb::data
