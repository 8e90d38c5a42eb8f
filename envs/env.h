// BatchedEnv: N copies of one MuJoCo task stepped in parallel (OpenMP), columns are envs.
//
// One mjModel is shared, one mjData per env (MuJoCo's constant/changing split). Step writes
// straight into preallocated StepBatch columns and allocates nothing. Same-step autoreset: an
// env whose episode ends this step writes its last observation to final_obs and its reset
// observation to obs. terminated (MDP end) and truncated (time limit, or diverged physics) are
// separate. Env i draws every random number from its own Rng seeded with
// SeedFor(seed, first_stream + i), so results do not depend on thread count or scheduling.
//
// Diverged physics (non-finite or huge qpos/qvel, or any MuJoCo warning such as bad qacc) never
// aborts the batch: that env's step is reported with zero reward, truncated = 1, final_obs = the
// last good observation (the state before the step), diverged(i) += 1, and the env is reset.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/binary_io.h"
#include "core/rng.h"
#include "envs/env_options.h"
#include "envs/env_spec.h"
#include "envs/model_loader.h"
#include "envs/tasks/task.h"

namespace afb::envs {

// Divergence thresholds (MuJoCo's own mjMAXVAL is 1e10; these catch blow-ups much earlier).
constexpr double kDivergedMaxAbsQpos = 1e5;
constexpr double kDivergedMaxAbsQvel = 1e3;

struct StepBatch {
  Eigen::MatrixXf obs;        // (obs_dim x N) observation to act on next (reset obs if ended)
  Eigen::MatrixXf final_obs;  // (obs_dim x N) observation this step reached; differs from obs
                              //   only where the episode ended (then: the last observation)
  Eigen::VectorXf reward;     // (N) sum of reward_terms, in float, in term order
  Eigen::Array<uint8_t, Eigen::Dynamic, 1> terminated;  // (N) MDP end
  Eigen::Array<uint8_t, Eigen::Dynamic, 1> truncated;   // (N) time limit or diverged
  Eigen::VectorXi elapsed;        // (N) steps in the episode this step belonged to (1..limit);
                                  //   0 after Reset
  Eigen::MatrixXf reward_terms;   // (num_terms x N) names in EnvSpec::reward_terms
  Eigen::VectorXf success;        // (N) maze tasks: 1 within 0.5 of the goal (else 0)
  Eigen::VectorXf goal_distance;  // (N) maze tasks: ||xy - goal|| (else 0)
  Eigen::VectorXi diverged;       // (N) cumulative count of diverged steps since Reset
};

// Everything needed to continue one env bitwise-identically (also across a checkpoint).
struct EnvState {
  std::vector<double> qpos;            // (nq)
  std::vector<double> qvel;            // (nv)
  std::vector<double> act;             // (na)
  std::vector<double> qacc_warmstart;  // (nv) MuJoCo's solver warm start
  double time = 0.0;
  TaskState task;    // goal
  Rng::State rng{};  // the env's generator
  int elapsed = 0;   // steps taken in the current episode
  int diverged = 0;  // cumulative diverged steps

  void Serialize(BinaryWriter& w) const;
  // Reads what Serialize wrote; throws afb::Error on a corrupt or mismatched payload.
  void Deserialize(BinaryReader& r);
  bool operator==(const EnvState&) const = default;
};

class BatchedEnv {
 public:
  // Throws afb::Error for an unknown name (listing the known names) or num_envs <= 0.
  BatchedEnv(const std::string& env_name, int num_envs, const EnvOptions& options = {});
  ~BatchedEnv();
  BatchedEnv(const BatchedEnv&) = delete;
  BatchedEnv& operator=(const BatchedEnv&) = delete;

  // The task's spec, with the options' episode limit in force.
  const EnvSpec& spec() const { return spec_; }
  int num_envs() const { return num_envs_; }
  const EnvOptions& options() const { return options_; }
  // A batch with every buffer sized for this env (zeros).
  StepBatch MakeBatch() const;

  // Seeds env i from SeedFor(seed, first_stream + i), draws goals, resets every env, writes
  // obs (= final_obs), goal status, and zeros reward/flags/elapsed/diverged into out.
  void Reset(uint64_t seed, StepBatch* out);
  // actions (act_dim x N), clipped to [-1, 1] (non-finite entries act as 0). Throws afb::Error
  // on a wrong shape. out is resized only if its shapes are wrong.
  void Step(const Eigen::Ref<const Eigen::MatrixXf>& actions, StepBatch* out);

  // Snapshot and restore of one env (SetState runs mj_forward, then restores the warm start).
  EnvState GetState(int i) const;
  void SetState(int i, const EnvState& state);
  // Sets qpos (nq), qvel (nv) and runs mj_forward; elapsed, goal and rng are kept. For dataset
  // validation (replaying infos/qpos, infos/qvel) and teleporting in tests.
  void SetPhysicsState(int i, const double* qpos, const double* qvel);
  // The observation of env i's current state: obs (obs_dim).
  void Observe(int i, float* obs) const;
  // Maze tasks: the goal of env i (observation coordinates), and a way to move it without a
  // reset (maze2d data generation picks new targets mid-trajectory).
  std::array<double, 2> goal(int i) const;
  void SetGoal(int i, double x, double y);

  const mjModel* model() const { return model_.get(); }
  mjData* data(int i);
  const mjData* data(int i) const;

 private:
  struct Slot;  // per-env mutable state (rng, task state, counters, scratch)

  void CheckIndex(int i) const;
  int Threads() const;
  void ResetEnv(int i, bool new_run);
  void StepEnv(int i, const float* action, StepBatch* out);
  void WriteControl(const float* action, double* clipped, mjData* d) const;
  bool Diverged(const mjData* d) const;
  void EnsureShapes(StepBatch* out) const;

  EnvOptions options_;
  int num_envs_ = 0;
  std::unique_ptr<Task> task_;
  EnvSpec spec_;
  ModelPtr model_;
  std::vector<DataPtr> datas_;                   // (N)
  std::vector<Slot> slots_;                      // (N)
  std::vector<double> ctrl_center_, ctrl_half_;  // (nu) actuator ctrlrange midpoint, half-width
};

// Number of MuJoCo warnings reported through the counting handler BatchedEnv installs when no
// mju_user_warning handler is set (keeps MuJoCo from printing and writing MUJOCO_LOG.TXT).
int64_t MujocoWarningCount();

}  // namespace afb::envs
