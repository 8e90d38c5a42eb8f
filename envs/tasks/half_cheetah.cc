// HalfCheetah (gym 0.18 half_cheetah.py, v2 class; facts.md 3.1).
//
// Observation (17): qpos[1:9] (rootz, rooty, 6 joint angles), qvel (9); no clipping.
// Action (6) in [-1, 1]: motor torques, gears 120/90/60/120/60/30.
// Reward: forward = (x_after - x_before) / dt, ctrl = -0.1 * |a|^2. Never terminates.
// Start: qpos0 + U(-0.1, 0.1), qvel = 0.1 * N(0, 1). Episode limit 1000, frame_skip 5, dt 0.05.
#include <string>

#include "envs/assets.h"
#include "envs/tasks/task.h"

namespace afb::envs {
namespace {

class HalfCheetahTask : public Task {
 public:
  HalfCheetahTask() {
    spec_.name = "halfcheetah";
    spec_.family = "locomotion";
    spec_.obs_dim = 17;
    spec_.act_dim = 6;
    spec_.nq = 9;
    spec_.nv = 9;
    spec_.max_episode_steps = 1000;
    spec_.frame_skip = 5;
    spec_.reward_terms = {"forward", "ctrl"};
  }

  std::string ModelXml() const override { return std::string(AssetXml("halfcheetah.xml")); }

  void ResetEpisode(const mjModel* m, mjData* d, Rng* rng, TaskState*) const override {
    AddUniformQposNoise(m, d, rng, 0.1);
    SetNormalQvel(m, d, rng, 0.1);
  }

  void Observe(const mjData* d, const TaskState&, float* obs) const override {
    for (int j = 1; j < 9; ++j) *obs++ = static_cast<float>(d->qpos[j]);
    for (int j = 0; j < 9; ++j) *obs++ = static_cast<float>(d->qvel[j]);
  }

  StepOutcome Evaluate(const mjData* d, const double* qpos_before, const double* action,
                       const TaskState&, float* terms) const override {
    const double dt = spec_.timestep * spec_.frame_skip;
    terms[0] = static_cast<float>((d->qpos[0] - qpos_before[0]) / dt);
    terms[1] = static_cast<float>(-0.1 * SquaredNorm(action, 6));
    return {};
  }
};

}  // namespace

std::unique_ptr<Task> MakeHalfCheetahTask() { return std::make_unique<HalfCheetahTask>(); }

}  // namespace afb::envs
