// The task registry (one explicit list) and helpers shared by tasks.
#include "envs/tasks/task.h"

#include <fmt/format.h>

#include <cmath>

#include "core/error.h"

namespace afb::envs {

void Task::Bind(const mjModel* m) {
  // the model must have the sizes the spec promises
  AFB_CHECK_EQ(m->nu, spec_.act_dim, "{}: actuators vs action dim", spec_.name);
  if (spec_.nq) AFB_CHECK_EQ(m->nq, spec_.nq, "{}: model nq", spec_.name);
  if (spec_.nv) AFB_CHECK_EQ(m->nv, spec_.nv, "{}: model nv", spec_.name);
  spec_.nq = m->nq;
  spec_.nv = m->nv;
  spec_.timestep = m->opt.timestep;
}

const std::vector<std::string>& EnvNames() {
  static const std::vector<std::string> kNames = {
      "halfcheetah",  "hopper",        "walker2d",       "maze2d-umaze",  "maze2d-medium",
      "maze2d-large", "antmaze-umaze", "antmaze-medium", "antmaze-large", "ant-goal"};
  return kNames;
}

std::unique_ptr<Task> MakeAntGoalTask();  // envs/tasks/ant_goal.cc (datasets' goal reacher)

std::unique_ptr<Task> MakeTask(const std::string& name, const EnvOptions& options) {
  if (name == "ant-goal") return MakeAntGoalTask();
  if (name == "halfcheetah") return MakeHalfCheetahTask();
  if (name == "hopper") return MakeHopperTask();
  if (name == "walker2d") return MakeWalker2dTask();
  if (name.starts_with("maze2d-")) {
    const std::string size = name.substr(7);
    if (size == "umaze" || size == "medium" || size == "large")
      return MakeMaze2dTask(size, options);
  }
  if (name.starts_with("antmaze-")) {
    const std::string size = name.substr(8);
    if (size == "umaze" || size == "medium" || size == "large")
      return MakeAntMazeTask(size, options);
  }
  Fail("unknown env '{}' (known: {})", name, fmt::join(EnvNames(), ", "));
}

void AddUniformQposNoise(const mjModel* m, mjData* d, Rng* rng, double scale) {
  for (int j = 0; j < m->nq; ++j) d->qpos[j] = m->qpos0[j] + rng->Uniform(-scale, scale);
}

void SetUniformQvel(const mjModel* m, mjData* d, Rng* rng, double scale) {
  for (int j = 0; j < m->nv; ++j) d->qvel[j] = rng->Uniform(-scale, scale);
}

void SetNormalQvel(const mjModel* m, mjData* d, Rng* rng, double scale) {
  for (int j = 0; j < m->nv; ++j) d->qvel[j] = scale * rng->Normal();
}

double SquaredNorm(const double* a, int n) {
  double s = 0.0;
  for (int j = 0; j < n; ++j) s += a[j] * a[j];
  return s;
}

std::string InsertWalls(std::string xml, const std::string& walls) {
  const std::string marker = "<!-- AFB_MAZE_WALLS -->";
  const size_t at = xml.find(marker);
  AFB_CHECK(at != std::string::npos, "maze model has no wall marker");
  xml.replace(at, marker.size(), walls);
  return xml;
}

StepOutcome XyGoalTask::GoalStatus(const mjData* d, const TaskState& ts) const {
  const double dx = d->qpos[0] - ts.goal[0], dy = d->qpos[1] - ts.goal[1];
  const double dist = std::sqrt(dx * dx + dy * dy);
  return {.terminated = false,
          .success = dist <= 0.5 ? 1.0f : 0.0f,
          .goal_distance = static_cast<float>(dist)};
}

StepOutcome XyGoalTask::Evaluate(const mjData* d, const double*, const double*, const TaskState& ts,
                                 float* terms) const {
  StepOutcome out = GoalStatus(d, ts);
  terms[0] = out.success;
  out.terminated = terminate_at_goal_ && out.success > 0.0f;
  return out;
}

}  // namespace afb::envs
