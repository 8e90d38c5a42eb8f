// Walker2d (gym 0.18 walker2d.py, v2 class; facts.md 3.3).
//
// Observation (17): qpos[1:9] (height, angle, 6 joints), clip(qvel, -10, 10) (9).
// Action (6) in [-1, 1]: right thigh/leg/foot, left thigh/leg/foot torques, gear 100.
// Reward: forward = (x_after - x_before) / dt, healthy = 1, ctrl = -1e-3 * |a|^2.
// Terminated unless 0.8 < height < 2.0 and -1 < angle < 1 (the v2 class checks nothing else).
// Start: qpos0 + U(-0.005, 0.005), qvel = U(-0.005, 0.005). Limit 1000, frame_skip 4, dt 0.008.
#include <algorithm>
#include <cmath>
#include <string>

#include "envs/assets.h"
#include "envs/tasks/task.h"

namespace afb::envs {
namespace {

class Walker2dTask : public Task {
 public:
  Walker2dTask() {
    spec_.name = "walker2d";
    spec_.family = "locomotion";
    spec_.obs_dim = 17;
    spec_.act_dim = 6;
    spec_.nq = 9;
    spec_.nv = 9;
    spec_.max_episode_steps = 1000;
    spec_.frame_skip = 4;
    spec_.reward_terms = {"forward", "healthy", "ctrl"};
  }

  std::string ModelXml() const override { return std::string(AssetXml("walker2d.xml")); }

  void ResetEpisode(const mjModel* m, mjData* d, Rng* rng, TaskState*) const override {
    AddUniformQposNoise(m, d, rng, 0.005);
    SetUniformQvel(m, d, rng, 0.005);
  }

  void Observe(const mjData* d, const TaskState&, float* obs) const override {
    for (int j = 1; j < 9; ++j) *obs++ = static_cast<float>(d->qpos[j]);
    for (int j = 0; j < 9; ++j) *obs++ = static_cast<float>(std::clamp(d->qvel[j], -10.0, 10.0));
  }

  StepOutcome Evaluate(const mjData* d, const double* qpos_before, const double* action,
                       const TaskState&, float* terms) const override {
    const double dt = spec_.timestep * spec_.frame_skip;
    terms[0] = static_cast<float>((d->qpos[0] - qpos_before[0]) / dt);
    terms[1] = 1.0f;
    terms[2] = static_cast<float>(-1e-3 * SquaredNorm(action, 6));
    const double height = d->qpos[1], angle = d->qpos[2];
    const bool healthy = height > 0.8 && height < 2.0 && angle > -1.0 && angle < 1.0;
    return {.terminated = !healthy};
  }
};

}  // namespace

std::unique_ptr<Task> MakeWalker2dTask() { return std::make_unique<Walker2dTask>(); }

}  // namespace afb::envs
