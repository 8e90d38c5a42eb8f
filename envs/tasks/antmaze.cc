// AntMaze (D4RL d4rl/locomotion/ant.py AntMazeEnv with maze_env.py, eval maps; facts.md 3.6).
//
// Observation (29): qpos[0:15] (torso xyz, quaternion, 8 joints), qvel[0:14]; no goal appended.
// Action (8) in [-1, 1], scaled onto the motors' ctrlrange [-30, 30] (gear 1), as D4RL's
// NormalizedBoxEnv does. Order: hip_4, ankle_4, hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3.
// Reward: goal = 1 if ||xy - goal|| <= 0.5 else 0. Terminated on that step when
// terminate_at_goal (default true: D4RL's eval flag); the ant's own healthy check is discarded.
// Goal (D4RL goal_sampler): a 'G' cell center + U(0, 1) + U(0, 0.5) per axis, clamped at >= 0.
// Start: qpos0 + U(-0.1, 0.1) on all 15 coordinates (torso near the origin), qvel = 0.1 * N(0, 1);
// AntStart::kRandomFreeCell then moves xy to a random free cell. Limits: umaze 700, else 1000.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "envs/assets.h"
#include "envs/maze_layout.h"
#include "envs/tasks/task.h"

namespace afb::envs {
namespace {

class AntMazeTask : public XyGoalTask {
 public:
  AntMazeTask(const std::string& size, const EnvOptions& options)
      : layout_(AntMazeLayout(size)), options_(options) {
    spec_.name = "antmaze-" + size;
    spec_.family = "antmaze";
    spec_.obs_dim = 29;
    spec_.act_dim = 8;
    spec_.nq = 15;
    spec_.nv = 14;
    spec_.max_episode_steps = size == "umaze" ? 700 : 1000;
    spec_.frame_skip = 5;
    spec_.reward_terms = {"goal"};
    spec_.has_goal = true;
    terminate_at_goal_ = options.terminate_at_goal.value_or(true);
  }

  std::string ModelXml() const override {
    // one 4 x 4 x 2 m box per wall cell, the 'R' cell center at the origin
    std::string walls;
    const double half = 0.5 * kAntMazeScaling, half_h = 0.5 * kAntMazeHeight * kAntMazeScaling;
    for (int r = 0; r < layout_.rows(); ++r)
      for (int c = 0; c < layout_.cols(); ++c)
        if (layout_.IsWall({r, c})) {
          const Eigen::Vector2d p = AntMazeCellCenter(layout_, {r, c});
          walls += fmt::format(
              "<geom name=\"block_{}_{}\" type=\"box\" pos=\"{} {} {}\" size=\"{} {} {}\" "
              "contype=\"1\" conaffinity=\"1\" rgba=\"0.7 0.5 0.3 1\"/>\n    ",
              r, c, p.x(), p.y(), half_h, half, half, half_h);
        }
    return InsertWalls(std::string(AssetXml("antmaze.xml")), walls);
  }

  void SampleGoal(Rng* rng, TaskState* ts) const override {
    if (options_.goal) {
      ts->goal[0] = (*options_.goal)[0];
      ts->goal[1] = (*options_.goal)[1];
      return;
    }
    // D4RL goal_sampler: a goal cell, + U(0, scaling/4) per axis, + U(0, 0.5) * scaling/4
    const std::vector<Cell>& cells = layout_.goal_cells();
    const Cell c = cells[rng->UniformInt(cells.size())];
    Eigen::Vector2d xy = AntMazeCellCenter(layout_, c);
    xy.x() += rng->Uniform(0.0, 0.25 * kAntMazeScaling);
    xy.y() += rng->Uniform(0.0, 0.25 * kAntMazeScaling);
    xy.x() += rng->Uniform(0.0, 0.5) * 0.25 * kAntMazeScaling;
    xy.y() += rng->Uniform(0.0, 0.5) * 0.25 * kAntMazeScaling;
    ts->goal[0] = std::max(xy.x(), 0.0);
    ts->goal[1] = std::max(xy.y(), 0.0);
  }

  void ResetEpisode(const mjModel* m, mjData* d, Rng* rng, TaskState*) const override {
    AddUniformQposNoise(m, d, rng, 0.1);
    SetNormalQvel(m, d, rng, 0.1);
    if (options_.ant_start == AntStart::kRandomFreeCell) {
      // D4RL _get_reset_location: a free cell (not the goal) + U(0, 0.5) * scaling/2 per axis
      const std::vector<Cell>& cells = layout_.empty_cells();
      const Cell c = cells[rng->UniformInt(cells.size())];
      const Eigen::Vector2d xy = AntMazeCellCenter(layout_, c);
      const double dx = rng->Uniform(0.0, 0.5) * 0.5 * kAntMazeScaling;
      const double dy = rng->Uniform(0.0, 0.5) * 0.5 * kAntMazeScaling;
      d->qpos[0] = std::max(xy.x() + dx, 0.0);
      d->qpos[1] = std::max(xy.y() + dy, 0.0);
    }
  }

  void Observe(const mjData* d, const TaskState&, float* obs) const override {
    for (int j = 0; j < 15; ++j) *obs++ = static_cast<float>(d->qpos[j]);
    for (int j = 0; j < 14; ++j) *obs++ = static_cast<float>(d->qvel[j]);
  }

 private:
  const MazeLayout& layout_;
  EnvOptions options_;
};

}  // namespace

std::unique_ptr<Task> MakeAntMazeTask(const std::string& size, const EnvOptions& options) {
  return std::make_unique<AntMazeTask>(size, options);
}

}  // namespace afb::envs
