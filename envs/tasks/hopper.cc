// Hopper (gym 0.18 hopper.py, v2 class; facts.md 3.2).
//
// Observation (11): qpos[1:6] (height, angle, 3 joints), clip(qvel, -10, 10) (6).
// Action (3) in [-1, 1]: thigh, leg, foot torques, gear 200.
// Reward: forward = (x_after - x_before) / dt, healthy = 1 (also on the terminal step),
//   ctrl = -1e-3 * |a|^2.
// Terminated unless: all of qpos, qvel finite, |[qpos, qvel][2:]| < 100, height > 0.7,
//   |angle| < 0.2.
// Start: qpos0 + U(-0.005, 0.005), qvel = U(-0.005, 0.005). Limit 1000, frame_skip 4, dt 0.008.
#include <algorithm>
#include <cmath>
#include <string>

#include "envs/assets.h"
#include "envs/tasks/task.h"

namespace afb::envs {
namespace {

class HopperTask : public Task {
 public:
  HopperTask() {
    spec_.name = "hopper";
    spec_.family = "locomotion";
    spec_.obs_dim = 11;
    spec_.act_dim = 3;
    spec_.nq = 6;
    spec_.nv = 6;
    spec_.max_episode_steps = 1000;
    spec_.frame_skip = 4;
    spec_.reward_terms = {"forward", "healthy", "ctrl"};
  }

  std::string ModelXml() const override { return std::string(AssetXml("hopper.xml")); }

  void ResetEpisode(const mjModel* m, mjData* d, Rng* rng, TaskState*) const override {
    AddUniformQposNoise(m, d, rng, 0.005);
    SetUniformQvel(m, d, rng, 0.005);
  }

  void Observe(const mjData* d, const TaskState&, float* obs) const override {
    for (int j = 1; j < 6; ++j) *obs++ = static_cast<float>(d->qpos[j]);
    for (int j = 0; j < 6; ++j) *obs++ = static_cast<float>(std::clamp(d->qvel[j], -10.0, 10.0));
  }

  StepOutcome Evaluate(const mjData* d, const double* qpos_before, const double* action,
                       const TaskState&, float* terms) const override {
    const double dt = spec_.timestep * spec_.frame_skip;
    terms[0] = static_cast<float>((d->qpos[0] - qpos_before[0]) / dt);
    terms[1] = 1.0f;
    terms[2] = static_cast<float>(-1e-3 * SquaredNorm(action, 3));
    // healthy: finite, bounded state, upright
    bool healthy = true;
    for (int j = 0; j < 6; ++j) {
      healthy &= std::isfinite(d->qpos[j]) && std::isfinite(d->qvel[j]);
      if (j >= 2) healthy &= std::abs(d->qpos[j]) < 100.0;
      healthy &= std::abs(d->qvel[j]) < 100.0;  // state_vector[2:] includes all of qvel
    }
    healthy &= d->qpos[1] > 0.7 && std::abs(d->qpos[2]) < 0.2;
    return {.terminated = !healthy};
  }
};

}  // namespace

std::unique_ptr<Task> MakeHopperTask() { return std::make_unique<HopperTask>(); }

}  // namespace afb::envs
