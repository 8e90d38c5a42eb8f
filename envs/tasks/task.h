// A task = what makes one MuJoCo model an RL env: spec, reset, observe, reward, termination.
//
// The physics plumbing (one model, N datas, action clipping and scaling, frame skip, divergence
// handling, autoreset) lives in envs/env.cc and is shared; a task only fills in the small
// per-family pieces, EnvPool style. Tasks are immutable after Bind(); per-env mutable state is
// in TaskState so BatchedEnv can snapshot and restore it.
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <string>
#include <vector>

#include "core/rng.h"
#include "envs/env_options.h"
#include "envs/env_spec.h"

namespace afb::envs {

// Per-env task state beyond the physics (part of EnvState).
struct TaskState {
  double goal[2] = {0.0, 0.0};  // maze tasks: target xy in observation coordinates
  bool operator==(const TaskState&) const = default;
};

// What a task reports about the current physics state.
struct StepOutcome {
  bool terminated = false;     // MDP end (hopper fell, antmaze goal reached with the eval flag)
  float success = 0.0f;        // maze tasks: 1 within 0.5 of the goal
  float goal_distance = 0.0f;  // maze tasks: ||xy - goal||
};

class Task {
 public:
  virtual ~Task() = default;

  // Static description; nq, nv and timestep are filled from the model by Bind().
  const EnvSpec& spec() const { return spec_; }
  // The MJCF text of this task's model (with generated maze walls where needed).
  virtual std::string ModelXml() const = 0;
  // Checks the compiled model against the spec and caches ids; throws afb::Error on mismatch.
  virtual void Bind(const mjModel* m);

  // Start of a seeded run and, with resample_goal_each_episode, of every episode: the goal.
  virtual void SampleGoal(Rng* rng, TaskState* ts) const {}
  // Episode reset: `d` was just mj_resetData'd; set qpos/qvel (the caller runs mj_forward).
  virtual void ResetEpisode(const mjModel* m, mjData* d, Rng* rng, TaskState* ts) const = 0;
  // Just before the frame_skip mj_steps (ctrl is already written).
  virtual void BeforeStep(const mjModel* m, mjData* d) const {}
  // Observation of the current state: obs (obs_dim).
  virtual void Observe(const mjData* d, const TaskState& ts, float* obs) const = 0;
  // After a step: reward terms (num_terms) and termination. qpos_before (nq) is the state
  // before the step; action (act_dim) is the clipped action in [-1, 1].
  virtual StepOutcome Evaluate(const mjData* d, const double* qpos_before, const double* action,
                               const TaskState& ts, float* terms) const = 0;
  // success and goal_distance of the current state, without a step (after reset).
  virtual StepOutcome GoalStatus(const mjData* d, const TaskState& ts) const { return {}; }

 protected:
  EnvSpec spec_;
};

// Maze tasks: the goal is an xy point (qpos[0:2]); sparse reward 1 within 0.5 of it (one
// reward term), success and distance reported, termination at the goal if the task says so.
class XyGoalTask : public Task {
 public:
  StepOutcome GoalStatus(const mjData* d, const TaskState& ts) const override;
  StepOutcome Evaluate(const mjData* d, const double* qpos_before, const double* action,
                       const TaskState& ts, float* terms) const override;

 protected:
  bool terminate_at_goal_ = false;
};

// The task behind a registry name; throws afb::Error listing the known names.
std::unique_ptr<Task> MakeTask(const std::string& name, const EnvOptions& options);

// --- helpers shared by tasks ---
// qpos = qpos0 + U(-scale, scale), per coordinate, in order.
void AddUniformQposNoise(const mjModel* m, mjData* d, Rng* rng, double scale);
// qvel = U(-scale, scale) (hopper/walker) or scale * N(0, 1) (cheetah, ant, maze2d).
void SetUniformQvel(const mjModel* m, mjData* d, Rng* rng, double scale);
void SetNormalQvel(const mjModel* m, mjData* d, Rng* rng, double scale);
// Sum of squares of the clipped action.
double SquaredNorm(const double* a, int n);
// A wall box per wall cell, as MJCF text, for the marker "<!-- AFB_MAZE_WALLS -->".
std::string InsertWalls(std::string xml, const std::string& walls);

// Task constructors (one file each in envs/tasks/).
std::unique_ptr<Task> MakeHalfCheetahTask();
std::unique_ptr<Task> MakeHopperTask();
std::unique_ptr<Task> MakeWalker2dTask();
std::unique_ptr<Task> MakeMaze2dTask(const std::string& size, const EnvOptions& options);
std::unique_ptr<Task> MakeAntMazeTask(const std::string& size, const EnvOptions& options);

}  // namespace afb::envs
