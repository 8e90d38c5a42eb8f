// BatchedEnv: shared physics plumbing for every task (envs/tasks/).
#include "envs/env.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>

#include "core/error.h"

namespace afb::envs {

namespace {

std::atomic<int64_t> g_warning_count{0};
void CountingWarningHandler(const char*) { g_warning_count.fetch_add(1); }

// Warnings that mean the physics of this step cannot be trusted (everything but vgeom).
constexpr int kBadWarnings[] = {mjWARN_INERTIA, mjWARN_CONTACTFULL, mjWARN_CNSTRFULL,
                                mjWARN_BADQPOS, mjWARN_BADQVEL,     mjWARN_BADQACC,
                                mjWARN_BADCTRL};

constexpr uint32_t kEnvStateVersion = 1;

}  // namespace

int64_t MujocoWarningCount() { return g_warning_count.load(); }

// --- per-env mutable state ---
struct alignas(64) BatchedEnv::Slot {
  Rng rng;
  TaskState task;
  int elapsed = 0;
  int diverged = 0;
  std::vector<double> qpos_before;  // (nq) state at the start of the step
  std::vector<double> qvel_before;  // (nv)
  std::vector<double> action;       // (act_dim) clipped action of the step
};

// --- EnvState serialization ---
void EnvState::Serialize(BinaryWriter& w) const {
  w.Put<uint32_t>(kEnvStateVersion);
  w.PutVector(qpos);
  w.PutVector(qvel);
  w.PutVector(act);
  w.PutVector(qacc_warmstart);
  w.Put(time);
  w.Put(task);
  w.Put(rng);
  w.Put<int32_t>(elapsed);
  w.Put<int32_t>(diverged);
}

void EnvState::Deserialize(BinaryReader& r) {
  const uint32_t version = r.Get<uint32_t>();
  if (version != kEnvStateVersion)
    Fail("{}: env state version {} (this build reads version {})", r.what(), version,
         kEnvStateVersion);
  r.GetVector(&qpos, 1 << 20);
  r.GetVector(&qvel, 1 << 20);
  r.GetVector(&act, 1 << 20);
  r.GetVector(&qacc_warmstart, 1 << 20);
  time = r.Get<double>();
  task = r.Get<TaskState>();
  rng = r.Get<Rng::State>();
  elapsed = r.Get<int32_t>();
  diverged = r.Get<int32_t>();
}

// --- construction ---
BatchedEnv::BatchedEnv(const std::string& env_name, int num_envs, const EnvOptions& options)
    : options_(options), num_envs_(num_envs) {
  AFB_CHECK_GT(num_envs, 0, "BatchedEnv('{}'): num_envs must be positive", env_name);
  AFB_CHECK_GE(options.num_threads, 0, "BatchedEnv('{}'): num_threads", env_name);
  if (!mju_user_warning) mju_user_warning = CountingWarningHandler;

  // task and shared model
  task_ = MakeTask(env_name, options);
  const std::string xml = task_->ModelXml();
  model_ = LoadModelFromXml(xml, env_name);
  if (options.capsule_inertia == CapsuleInertia::kLegacy)
    UseLegacyCapsuleInertia(model_.get(), env_name, SetTotalMassOf(xml));
  task_->Bind(model_.get());
  spec_ = task_->spec();
  AFB_CHECK_GE(options.max_episode_steps, 0, "BatchedEnv('{}'): max_episode_steps", env_name);
  if (options.max_episode_steps > 0) spec_.max_episode_steps = options.max_episode_steps;
  const mjModel* m = model_.get();

  // action space [-1, 1] mapped affinely onto each actuator's ctrlrange
  for (int j = 0; j < m->nu; ++j) {
    const double lo = m->actuator_ctrlrange[2 * j], hi = m->actuator_ctrlrange[2 * j + 1];
    AFB_CHECK(m->actuator_ctrllimited[j] && lo < hi, "{}: actuator {} needs a ctrlrange", env_name,
              j);
    ctrl_center_.push_back(0.5 * (lo + hi));
    ctrl_half_.push_back(0.5 * (hi - lo));
  }

  // one mjData and one slot per env, touched once here
  datas_.reserve(num_envs);
  slots_.resize(num_envs);
  for (int i = 0; i < num_envs; ++i) {
    datas_.emplace_back(mj_makeData(m));
    AFB_CHECK(datas_.back() != nullptr, "{}: mj_makeData failed for env {}", env_name, i);
    slots_[i].qpos_before.assign(m->nq, 0.0);
    slots_[i].qvel_before.assign(m->nv, 0.0);
    slots_[i].action.assign(m->nu, 0.0);
    mj_forward(m, datas_[i].get());
  }
}

BatchedEnv::~BatchedEnv() = default;

StepBatch BatchedEnv::MakeBatch() const {
  const int n = num_envs_, d = spec().obs_dim;
  StepBatch b;
  b.obs.setZero(d, n);
  b.final_obs.setZero(d, n);
  b.reward.setZero(n);
  b.terminated.setZero(n);
  b.truncated.setZero(n);
  b.elapsed.setZero(n);
  b.reward_terms.setZero(static_cast<int>(spec().reward_terms.size()), n);
  b.success.setZero(n);
  b.goal_distance.setZero(n);
  b.diverged.setZero(n);
  return b;
}

void BatchedEnv::EnsureShapes(StepBatch* out) const {
  AFB_CHECK(out != nullptr, "{}: StepBatch* is null", spec().name);
  const int n = num_envs_, d = spec().obs_dim;
  const int t = static_cast<int>(spec().reward_terms.size());
  if (out->obs.rows() != d || out->obs.cols() != n || out->final_obs.rows() != d ||
      out->final_obs.cols() != n || out->reward.size() != n || out->terminated.size() != n ||
      out->truncated.size() != n || out->elapsed.size() != n || out->reward_terms.rows() != t ||
      out->reward_terms.cols() != n || out->success.size() != n || out->goal_distance.size() != n ||
      out->diverged.size() != n)
    *out = MakeBatch();
}

int BatchedEnv::Threads() const {
  return options_.num_threads > 0 ? options_.num_threads : omp_get_max_threads();
}

void BatchedEnv::CheckIndex(int i) const {
  AFB_CHECK(i >= 0 && i < num_envs_, "{}: env index {} out of range [0, {})", spec().name, i,
            num_envs_);
}

// --- reset ---
void BatchedEnv::ResetEnv(int i, bool new_run) {
  const mjModel* m = model_.get();
  mjData* d = datas_[i].get();
  Slot& s = slots_[i];
  // goal first (D4RL draws it before the reset noise), then the start state
  if (new_run || options_.resample_goal_each_episode) task_->SampleGoal(&s.rng, &s.task);
  mj_resetData(m, d);
  task_->ResetEpisode(m, d, &s.rng, &s.task);
  mj_forward(m, d);
  std::memset(d->warning, 0, sizeof(d->warning));
  s.elapsed = 0;
}

void BatchedEnv::Reset(uint64_t seed, StepBatch* out) {
  EnsureShapes(out);
  const int nt = Threads();
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1 && num_envs_ > 1)
  for (int i = 0; i < num_envs_; ++i) {
    Slot& s = slots_[i];
    s.rng.Seed(SeedFor(seed, options_.first_stream + static_cast<uint64_t>(i)));
    s.diverged = 0;
    ResetEnv(i, /*new_run=*/true);
    // observation and goal status of the start state
    float* obs = out->obs.col(i).data();
    task_->Observe(datas_[i].get(), s.task, obs);
    out->final_obs.col(i) = out->obs.col(i);
    const StepOutcome g = task_->GoalStatus(datas_[i].get(), s.task);
    out->reward(i) = 0.0f;
    out->reward_terms.col(i).setZero();
    out->terminated(i) = 0;
    out->truncated(i) = 0;
    out->elapsed(i) = 0;
    out->success(i) = g.success;
    out->goal_distance(i) = g.goal_distance;
    out->diverged(i) = 0;
  }
}

// --- step ---
void BatchedEnv::WriteControl(const float* action, double* clipped, mjData* d) const {
  for (int j = 0; j < model_->nu; ++j) {
    const double a = std::isfinite(action[j]) ? std::clamp<double>(action[j], -1.0, 1.0) : 0.0;
    clipped[j] = a;
    d->ctrl[j] = ctrl_center_[j] + a * ctrl_half_[j];
  }
}

bool BatchedEnv::Diverged(const mjData* d) const {
  for (int w : kBadWarnings)
    if (d->warning[w].number > 0) return true;
  const mjModel* m = model_.get();
  for (int j = 0; j < m->nq; ++j)
    if (!(std::abs(d->qpos[j]) <= kDivergedMaxAbsQpos)) return true;  // also catches NaN
  for (int j = 0; j < m->nv; ++j)
    if (!(std::abs(d->qvel[j]) <= kDivergedMaxAbsQvel)) return true;
  return false;
}

void BatchedEnv::StepEnv(int i, const float* action, StepBatch* out) {
  const mjModel* m = model_.get();
  mjData* d = datas_[i].get();
  Slot& s = slots_[i];
  const EnvSpec& sp = spec_;

  // action -> ctrl; remember the state before the step
  WriteControl(action, s.action.data(), d);
  std::copy_n(d->qpos, m->nq, s.qpos_before.data());
  std::copy_n(d->qvel, m->nv, s.qvel_before.data());

  // physics: frame_skip steps
  task_->BeforeStep(m, d);
  for (int k = 0; k < sp.frame_skip; ++k) mj_step(m, d);

  // reward terms and termination, or the divergence fallback
  float* terms = out->reward_terms.col(i).data();
  StepOutcome outcome;
  const bool diverged = Diverged(d);
  if (!diverged) {
    outcome = task_->Evaluate(d, s.qpos_before.data(), s.action.data(), s.task, terms);
  } else {
    // report the last good state, with zero reward, as a truncated episode
    std::fill_n(terms, sp.reward_terms.size(), 0.0f);
    std::copy_n(s.qpos_before.data(), m->nq, d->qpos);
    std::copy_n(s.qvel_before.data(), m->nv, d->qvel);
    mj_forward(m, d);
    outcome = task_->GoalStatus(d, s.task);
    outcome.terminated = false;
    ++s.diverged;
  }
  float reward = 0.0f;
  for (size_t t = 0; t < sp.reward_terms.size(); ++t) reward += terms[t];
  ++s.elapsed;
  const bool truncated = diverged || s.elapsed >= sp.max_episode_steps;
  out->reward(i) = reward;
  out->terminated(i) = outcome.terminated ? 1 : 0;
  out->truncated(i) = truncated ? 1 : 0;
  out->elapsed(i) = s.elapsed;
  out->success(i) = outcome.success;
  out->goal_distance(i) = outcome.goal_distance;

  // observe; same-step autoreset of an ended episode
  float* final_obs = out->final_obs.col(i).data();
  task_->Observe(d, s.task, final_obs);
  if (outcome.terminated || truncated) {
    ResetEnv(i, /*new_run=*/false);
    task_->Observe(d, s.task, out->obs.col(i).data());
  } else {
    out->obs.col(i) = out->final_obs.col(i);
  }
  out->diverged(i) = s.diverged;
}

void BatchedEnv::Step(const Eigen::Ref<const Eigen::MatrixXf>& actions, StepBatch* out) {
  if (actions.rows() != spec().act_dim || actions.cols() != num_envs_)
    Fail("{}: actions have shape ({} x {}), expected (act_dim {} x num_envs {})", spec().name,
         actions.rows(), actions.cols(), spec().act_dim, num_envs_);
  EnsureShapes(out);
  const int nt = Threads();
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1 && num_envs_ > 1)
  for (int i = 0; i < num_envs_; ++i) StepEnv(i, actions.col(i).data(), out);
}

// --- state access ---
EnvState BatchedEnv::GetState(int i) const {
  CheckIndex(i);
  const mjModel* m = model_.get();
  const mjData* d = datas_[i].get();
  const Slot& s = slots_[i];
  EnvState st;
  st.qpos.assign(d->qpos, d->qpos + m->nq);
  st.qvel.assign(d->qvel, d->qvel + m->nv);
  st.act.assign(d->act, d->act + m->na);
  st.qacc_warmstart.assign(d->qacc_warmstart, d->qacc_warmstart + m->nv);
  st.time = d->time;
  st.task = s.task;
  st.rng = s.rng.state();
  st.elapsed = s.elapsed;
  st.diverged = s.diverged;
  return st;
}

void BatchedEnv::SetState(int i, const EnvState& st) {
  CheckIndex(i);
  const mjModel* m = model_.get();
  AFB_CHECK(st.qpos.size() == size_t(m->nq) && st.qvel.size() == size_t(m->nv) &&
                st.act.size() == size_t(m->na) && st.qacc_warmstart.size() == size_t(m->nv),
            "{}: env state sizes qpos {} qvel {} act {} warmstart {} vs model nq {} nv {} na {}",
            spec().name, st.qpos.size(), st.qvel.size(), st.act.size(), st.qacc_warmstart.size(),
            m->nq, m->nv, m->na);
  AFB_CHECK(st.elapsed >= 0 && st.elapsed < spec().max_episode_steps,
            "{}: env state elapsed {} outside [0, {})", spec().name, st.elapsed,
            spec().max_episode_steps);
  mjData* d = datas_[i].get();
  std::copy(st.qpos.begin(), st.qpos.end(), d->qpos);
  std::copy(st.qvel.begin(), st.qvel.end(), d->qvel);
  std::copy(st.act.begin(), st.act.end(), d->act);
  d->time = st.time;
  mj_forward(m, d);
  std::copy(st.qacc_warmstart.begin(), st.qacc_warmstart.end(), d->qacc_warmstart);
  std::memset(d->warning, 0, sizeof(d->warning));
  Slot& s = slots_[i];
  s.task = st.task;
  s.rng.set_state(st.rng);
  s.elapsed = st.elapsed;
  s.diverged = st.diverged;
}

void BatchedEnv::SetPhysicsState(int i, const double* qpos, const double* qvel) {
  CheckIndex(i);
  const mjModel* m = model_.get();
  mjData* d = datas_[i].get();
  std::copy_n(qpos, m->nq, d->qpos);
  std::copy_n(qvel, m->nv, d->qvel);
  mj_forward(m, d);
}

void BatchedEnv::Observe(int i, float* obs) const {
  CheckIndex(i);
  task_->Observe(datas_[i].get(), slots_[i].task, obs);
}

std::array<double, 2> BatchedEnv::goal(int i) const {
  CheckIndex(i);
  return {slots_[i].task.goal[0], slots_[i].task.goal[1]};
}

void BatchedEnv::SetGoal(int i, double x, double y) {
  CheckIndex(i);
  slots_[i].task.goal[0] = x;
  slots_[i].task.goal[1] = y;
}

mjData* BatchedEnv::data(int i) {
  CheckIndex(i);
  return datas_[i].get();
}

const mjData* BatchedEnv::data(int i) const {
  CheckIndex(i);
  return datas_[i].get();
}

}  // namespace afb::envs
