// maze2d point mass (D4RL d4rl/pointmaze/maze_model.py MazeEnv, v1 = sparse reward;
// facts.md 3.5).
//
// Observation (4): qpos (x <-> maze row, y <-> column), qvel. Action (2) in [-1, 1]: forces, gear
// 100. Before the (single) mj_step the current qvel is clipped to [-5, 5].
// Reward: goal = 1 if ||qpos - goal|| <= 0.5 else 0, from the new state. Never terminates unless
// terminate_at_goal. Goal: the 'G' cell point (r_G, c_G), no noise.
// Start: a uniform cell among the empty cells (row-major) followed by the goal cell, qpos = cell
// point + U(-0.1, 0.1), qvel = 0.1 * N(0, 1). Limits: umaze 300, medium 600, large 800.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "envs/assets.h"
#include "envs/maze_layout.h"
#include "envs/tasks/task.h"

namespace afb::envs {
namespace {

class Maze2dTask : public XyGoalTask {
 public:
  Maze2dTask(const std::string& size, const EnvOptions& options)
      : layout_(Maze2dLayout(size)), options_(options) {
    spec_.name = "maze2d-" + size;
    spec_.family = "maze2d";
    spec_.obs_dim = 4;
    spec_.act_dim = 2;
    spec_.nq = 2;
    spec_.nv = 2;
    spec_.max_episode_steps = size == "umaze" ? 300 : size == "medium" ? 600 : 800;
    spec_.frame_skip = 1;
    spec_.reward_terms = {"goal"};
    spec_.has_goal = true;
    terminate_at_goal_ = options.terminate_at_goal.value_or(false);
    // D4RL's empty_and_goal_locations: sorted empty cells, then the goal cell
    reset_cells_ = layout_.empty_cells();
    reset_cells_.insert(reset_cells_.end(), layout_.goal_cells().begin(),
                        layout_.goal_cells().end());
  }

  std::string ModelXml() const override {
    // one box per wall cell at world (row + 1, col + 1, 0)
    std::string walls;
    for (int r = 0; r < layout_.rows(); ++r)
      for (int c = 0; c < layout_.cols(); ++c)
        if (layout_.IsWall({r, c}))
          walls += fmt::format(
              "<geom name=\"wall_{0}_{1}\" type=\"box\" pos=\"{2} {3} 0\" size=\"0.5 0.5 0.2\" "
              "conaffinity=\"1\" rgba=\".7 .5 .3 1\"/>\n    ",
              r, c, r + 1, c + 1);
    return InsertWalls(std::string(AssetXml("maze2d.xml")), walls);
  }

  void SampleGoal(Rng* rng, TaskState* ts) const override {
    if (options_.goal) {
      ts->goal[0] = (*options_.goal)[0];
      ts->goal[1] = (*options_.goal)[1];
    } else if (options_.resample_goal_each_episode) {
      // D4RL set_target(): a uniform reset cell + U(-0.1, 0.1)
      const Cell c = reset_cells_[rng->UniformInt(reset_cells_.size())];
      ts->goal[0] = c.row + rng->Uniform(-0.1, 0.1);
      ts->goal[1] = c.col + rng->Uniform(-0.1, 0.1);
    } else {
      const Cell g = layout_.goal();
      ts->goal[0] = g.row;
      ts->goal[1] = g.col;
    }
  }

  void ResetEpisode(const mjModel* m, mjData* d, Rng* rng, TaskState*) const override {
    const Cell c = reset_cells_[rng->UniformInt(reset_cells_.size())];
    d->qpos[0] = c.row + rng->Uniform(-0.1, 0.1);
    d->qpos[1] = c.col + rng->Uniform(-0.1, 0.1);
    SetNormalQvel(m, d, rng, 0.1);
  }

  void BeforeStep(const mjModel*, mjData* d) const override {
    d->qvel[0] = std::clamp(d->qvel[0], -5.0, 5.0);
    d->qvel[1] = std::clamp(d->qvel[1], -5.0, 5.0);
  }

  void Observe(const mjData* d, const TaskState&, float* obs) const override {
    obs[0] = static_cast<float>(d->qpos[0]);
    obs[1] = static_cast<float>(d->qpos[1]);
    obs[2] = static_cast<float>(d->qvel[0]);
    obs[3] = static_cast<float>(d->qvel[1]);
  }

 private:
  const MazeLayout& layout_;
  EnvOptions options_;
  std::vector<Cell> reset_cells_;
};

}  // namespace

std::unique_ptr<Task> MakeMaze2dTask(const std::string& size, const EnvOptions& options) {
  return std::make_unique<Maze2dTask>(size, options);
}

}  // namespace afb::envs
