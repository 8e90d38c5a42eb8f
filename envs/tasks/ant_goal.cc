// ant-goal: the antmaze ant in open space, trained to walk where a goal direction points; the
// goal reacher that drives the antmaze datasets (datagen/antmaze_recipe.cc).
//
// Model: envs/assets/antmaze.xml with no walls (D4RL's antmaze ant: timestep 0.02 RK4,
// frame_skip 5 -> dt 0.1, motors gear 1 / ctrlrange +-30, geom solref/solimp of facts.md 3.6).
// Observation (29): qpos[2:15] (torso z, quaternion, 8 joints), qvel[0:14], then the goal
// direction u_k rescaled to norm 10 (2) -- exactly what D4RL's data script fed its goal reacher:
// antmaze obs[2:29] + (waypoint - xy) / |waypoint - xy| * 10.
// Action (8) in [-1, 1], scaled onto [-30, 30]; motor order as antmaze.
// Goal directions: the episode's key (TaskState::goal[0], drawn at every reset) fixes a sequence
// of directions u_0, u_1, ..., each uniform on the circle, and how long each is held: u_k is in
// force for L_k env steps, L_k uniform on [25, 250] (2.5 to 25 s; about 7 directions per
// 1000-step episode), so the policy learns to turn at any heading and speed and to keep walking
// one way for long (a maze corridor is one direction for as long as the ant takes; with every
// direction held 50 steps, the first reacher stalled for good when a direction outlasted that).
// The state the direction depends on is mjData::time and the key, so snapshots and resumes
// reproduce it exactly.
// Reward: forward = (xy_after - xy_before) . u / dt (velocity along the commanded direction,
// = progress toward a waypoint far along u), healthy = +0.5 while healthy,
// ctrl = -0.1 * |a|^2.
// Terminated when unhealthy: torso z outside [0.2, 1.0] (gym ant) or tilted past 90 degrees
// (torso z axis pointing down: the ant flipped). Start: qpos0 + U(-0.1, 0.1), qvel = 0.1 N(0, 1)
// (D4RL's ant reset), so the start heading is near 0 and u_0 covers every relative direction.
// Limit 1000 steps. Decision note: envs/README.md ("ant-goal").
#include <cmath>
#include <numbers>
#include <string>

#include "envs/assets.h"
#include "envs/tasks/task.h"

namespace afb::envs {
namespace {

constexpr uint64_t kMinHold = 25, kMaxHold = 250;  // env steps a direction is held
constexpr double kGoalNorm = 10.0;
constexpr double kHealthyReward = 0.5;
constexpr double kCtrlWeight = 0.1;
constexpr double kMinZ = 0.2, kMaxZ = 1.0;

class AntGoalTask : public Task {
 public:
  AntGoalTask() {
    spec_.name = "ant-goal";
    spec_.family = "ant-goal";
    spec_.obs_dim = 29;
    spec_.act_dim = 8;
    spec_.nq = 15;
    spec_.nv = 14;
    spec_.max_episode_steps = 1000;
    spec_.frame_skip = 5;
    spec_.reward_terms = {"forward", "healthy", "ctrl"};
  }

  std::string ModelXml() const override {
    return InsertWalls(std::string(AssetXml("antmaze.xml")), "");
  }

  void Bind(const mjModel* m) override {
    Task::Bind(m);
    dt_ = spec_.timestep * spec_.frame_skip;
  }

  void ResetEpisode(const mjModel* m, mjData* d, Rng* rng, TaskState* ts) const override {
    AddUniformQposNoise(m, d, rng, 0.1);
    SetNormalQvel(m, d, rng, 0.1);
    // the episode key: 52 random bits, exact in a double
    ts->goal[0] = static_cast<double>(rng->Next() >> 12);
    ts->goal[1] = 0.0;
  }

  void Observe(const mjData* d, const TaskState& ts, float* obs) const override {
    for (int j = 2; j < 15; ++j) *obs++ = static_cast<float>(d->qpos[j]);
    for (int j = 0; j < 14; ++j) *obs++ = static_cast<float>(d->qvel[j]);
    double u[2];
    Direction(ts, d->time, u);
    *obs++ = static_cast<float>(kGoalNorm * u[0]);
    *obs++ = static_cast<float>(kGoalNorm * u[1]);
  }

  StepOutcome Evaluate(const mjData* d, const double* qpos_before, const double* action,
                       const TaskState& ts, float* terms) const override {
    // the direction the action was chosen for: the one in force before the step
    double u[2];
    Direction(ts, d->time - dt_, u);
    const double vx = (d->qpos[0] - qpos_before[0]) / dt_;
    const double vy = (d->qpos[1] - qpos_before[1]) / dt_;
    const bool healthy = Healthy(d->qpos);
    terms[0] = static_cast<float>(vx * u[0] + vy * u[1]);
    terms[1] = healthy ? static_cast<float>(kHealthyReward) : 0.0f;
    terms[2] = static_cast<float>(-kCtrlWeight * SquaredNorm(action, 8));
    return {.terminated = !healthy};
  }

 private:
  // Unit direction u_k in force at simulation time t (the env step index falls in segment k).
  void Direction(const TaskState& ts, double t, double* u) const {
    const auto step = static_cast<uint64_t>(std::floor(t / dt_ + 0.5));
    const auto key = static_cast<uint64_t>(ts.goal[0]);
    const uint64_t hold_key = SeedFor(key, "ant-goal/hold");
    uint64_t k = 0;
    for (uint64_t end = 0;; ++k) {
      end += kMinHold + SeedFor(hold_key, k) % (kMaxHold - kMinHold + 1);
      if (step < end) break;
    }
    const uint64_t bits = SeedFor(key, k);
    const double angle = 2.0 * std::numbers::pi * static_cast<double>(bits >> 11) * 0x1.0p-53;
    u[0] = std::cos(angle);
    u[1] = std::sin(angle);
  }

  // Torso height in range and torso z axis pointing up (qpos[3:7] = w, x, y, z).
  static bool Healthy(const double* qpos) {
    const double z = qpos[2];
    const double w = qpos[3], x = qpos[4], y = qpos[5], qz = qpos[6];
    const double up_z = w * w + qz * qz - x * x - y * y;  // (R[2][2] of the rotation) * |q|^2
    return std::isfinite(z) && z >= kMinZ && z <= kMaxZ && up_z > 0.0;
  }

  double dt_ = 0.1;
};

}  // namespace

std::unique_ptr<Task> MakeAntGoalTask() { return std::make_unique<AntGoalTask>(); }

}  // namespace afb::envs
