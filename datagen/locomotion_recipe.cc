#include "datagen/locomotion_recipe.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "algos/sac/replay_buffer.h"
#include "core/atomic_file.h"
#include "core/binary_io.h"
#include "core/error.h"
#include "core/rng.h"
#include "datagen/behavior_train.h"
#include "datagen/policy_rollout.h"
#include "datasets/cache.h"
#include "datasets/tasks.h"
#include "envs/env.h"

namespace afb::data {
namespace {

namespace fs = std::filesystem;

constexpr int64_t kMediumSize = 1000000;
constexpr int64_t kExpertSize = 1000000;
constexpr int64_t kMediumExpertCap = 2000000;

// Copies rows [from, from + n) of a (dim x N) column-major array onto the end of `to`.
template <typename T>
void AppendRows(const std::vector<T>& from, int dim, int64_t begin, int64_t n, std::vector<T>* to) {
  if (from.empty()) return;
  to->insert(to->end(), from.begin() + begin * dim, from.begin() + (begin + n) * dim);
}

// Rolls a behavior policy of the recipe's env out (seed stream named after what it makes, so
// the medium part of medium-expert is the medium dataset).
OfflineDataset Rollout(const LocomotionRecipe& r, const std::string& env,
                       const std::string& policy_path, const std::string& what, int64_t size) {
  BehaviorPolicy policy(env, policy_path);
  const nlohmann::json info = ReadPolicySidecar(policy_path);
  RolloutConfig rc;
  rc.env = env;
  rc.size = size;
  rc.seed = SeedFor(r.seed, fmt::format("{}-{}", env, what));
  rc.num_envs = r.num_envs;
  rc.threads = r.threads;
  rc.label = fmt::format("{} {} policy", env, what);
  rc.progress = r.progress;
  OfflineDataset d = RolloutPolicy(policy, rc);
  d.metadata["iteration"] = int64_t(info.value("env_steps", int64_t{0}));
  d.metadata["afbench/policy"] = info.dump();
  return d;
}

// The label a behavior policy carries in its sidecar, with its training progress.
std::string PolicyNote(const std::string& path) {
  const nlohmann::json j = ReadPolicySidecar(path);
  std::string note = fmt::format("{} policy at env step {}", j.value("label", "?"),
                                 j.value("env_steps", int64_t{-1}));
  if (j.contains("training_finished") && !j["training_finished"].get<bool>())
    note += fmt::format(" (best so far; training had reached {} of {} steps)",
                        j.value("evaluated_up_to", int64_t{-1}),
                        j["training"].value("total_steps", int64_t{-1}));
  return note;
}

OfflineDataset MediumReplay(const LocomotionRecipe& r, const TaskSpec& task,
                            const std::string& dir) {
  const std::string env = task.env;
  // 1. a file beside the policies (or from an earlier regeneration)
  const std::string work = r.work_dir.empty()
                               ? fmt::format("{}/behavior-replay/{}", DatasetCacheDir(), env)
                               : r.work_dir;
  for (const std::string& path : {MediumReplayPath(dir, env), MediumReplayPath(work, env)})
    if (fs::exists(path)) return ReadDataset(path);
  // 2. rerun the deterministic training to the medium policy's step
  const std::string medium = dir + "/medium.policy";
  const nlohmann::json info = ReadPolicySidecar(medium);
  const nlohmann::json& t = info.at("training");
  BehaviorTrainConfig c;
  c.env = env;
  c.seed = t.at("seed");
  c.eval_every = t.at("eval_every");
  c.eval_episodes = t.at("eval_episodes");
  c.checkpoint_every = t.at("checkpoint_every");
  c.buffer_size = t.at("buffer_size");
  c.gemm = t.value("gemm", std::string("eigen"));  // policies from before the field: Eigen
  AFB_CHECK_EQ(t.at("num_envs").get<int>(), 1, "medium policy's training num_envs");
  c.total_steps = c.replay_at = info.at("env_steps");
  c.threads = r.threads;
  c.out = work;
  c.command = fmt::format("medium-replay regeneration of {} (training: {})", medium,
                          info.value("command", "?"));
  c.progress = r.progress;
  fmt::print(stderr,
             "{}: no medium-replay file; rerunning the behavior training to env step {} in {}\n",
             task.name, c.total_steps, work);
  TrainBehavior(c);
  // The rerun must reproduce the committed medium policy bit for bit.
  const std::string snap = fmt::format("{}/snapshots/step-{}.policy", work, c.total_steps);
  if (ReadFile(snap) != ReadFile(medium))
    Fail(
        "{}: the rerun's policy at env step {} differs from {}; this build does not reproduce "
        "the behavior training (other compiler or CPU?), so medium-replay cannot be regenerated",
        snap, c.total_steps, medium);
  return ReadDataset(MediumReplayPath(work, env));
}

}  // namespace

std::string DefaultBehaviorDir() {
  if (const char* e = std::getenv("AFBENCH_BEHAVIOR"); e && *e) return e;
  const fs::path here = fs::path(AFB_SOURCE_DIR) / "datasets" / "behavior";
  if (fs::exists(here)) return here.string();
  return "datasets/behavior";
}

bool IsLocomotionTask(const std::string& task) {
  for (const TaskSpec& t : AllTasks())
    if ((t.name == task || t.d4rl_id == task) && t.family == "locomotion") return true;
  return false;
}

OfflineDataset ConcatMediumExpert(const OfflineDataset& medium, const OfflineDataset& expert,
                                  int64_t cap) {
  AFB_CHECK(medium.obs_dim == expert.obs_dim && medium.act_dim == expert.act_dim &&
                medium.nq == expert.nq && medium.nv == expert.nv,
            "medium ({}/{}) and expert ({}/{}) datasets have different dims", medium.obs_dim,
            medium.act_dim, expert.obs_dim, expert.act_dim);
  AFB_CHECK_GT(cap, int64_t{0}, "medium-expert cap");
  // Medium up to (and including) its last episode end.
  int64_t keep = medium.size;
  while (keep > 0 && !medium.terminals[keep - 1] && !medium.timeouts[keep - 1]) --keep;
  keep = std::min(keep, cap);
  const int64_t from_expert = std::min(expert.size, cap - keep);
  const bool has_next = !medium.next_observations.empty() && !expert.next_observations.empty();
  const bool has_infos = !medium.qpos.empty() && !expert.qpos.empty();

  OfflineDataset d;
  d.size = keep + from_expert;
  d.obs_dim = medium.obs_dim;
  d.act_dim = medium.act_dim;
  if (has_infos) {
    d.nq = medium.nq;
    d.nv = medium.nv;
  }
  for (const auto* part : {&medium, &expert}) {
    const int64_t n = part == &medium ? keep : from_expert;
    AppendRows(part->observations, d.obs_dim, 0, n, &d.observations);
    AppendRows(part->actions, d.act_dim, 0, n, &d.actions);
    AppendRows(part->rewards, 1, 0, n, &d.rewards);
    AppendRows(part->terminals, 1, 0, n, &d.terminals);
    AppendRows(part->timeouts, 1, 0, n, &d.timeouts);
    if (has_next) AppendRows(part->next_observations, d.obs_dim, 0, n, &d.next_observations);
    if (has_infos) {
      AppendRows(part->qpos, d.nq, 0, n, &d.qpos);
      AppendRows(part->qvel, d.nv, 0, n, &d.qvel);
    }
  }
  // D4RL's stitched file keeps the expert file's metadata.
  for (const auto& [k, v] : expert.metadata)
    if (k.rfind("afbench/", 0) != 0 || k == "afbench/policy") d.metadata[k] = v;
  d.metadata["afbench/medium_transitions"] = keep;
  d.metadata["afbench/expert_transitions"] = from_expert;
  d.CheckConsistent();
  return d;
}

OfflineDataset ReplayBufferToDataset(const sac::ReplayBuffer& buffer, const ReplaySource& source) {
  // The buffer's contents through its own serialisation (header, then the filled columns).
  BinaryWriter w;
  buffer.Save(&w);
  BinaryReader r(w.bytes(), "replay buffer");
  const int O = r.Get<int32_t>(), A = r.Get<int32_t>();
  const int64_t capacity = r.Get<int64_t>(), size = r.Get<int64_t>(), next = r.Get<int64_t>();
  AFB_CHECK(size < capacity || next == 0,
            "the replay buffer has wrapped (capacity {}); medium-replay needs every transition",
            capacity);
  std::vector<float> obs, act, next_obs, reward, r_g, terminated;
  r.GetVector(&obs);
  r.GetVector(&act);
  r.GetVector(&next_obs);
  r.GetVector(&reward);
  r.GetVector(&r_g);
  r.GetVector(&terminated);
  AFB_CHECK(int64_t(obs.size()) == O * size && int64_t(act.size()) == A * size &&
                int64_t(reward.size()) == size && int64_t(terminated.size()) == size,
            "replay buffer arrays do not match its header");

  // Replay the actions through the run's train envs: rows t with t % N == i belong to env i.
  const int N = source.num_envs;
  AFB_CHECK(size % N == 0, "replay buffer size {} not a multiple of {} envs", size, N);
  envs::EnvOptions options;
  options.num_threads = source.threads;
  envs::BatchedEnv env(source.env, N, options);
  const envs::EnvSpec& spec = env.spec();
  AFB_CHECK(spec.obs_dim == O && spec.act_dim == A, "replay buffer is {}x{}, env {} is {}x{}", O, A,
            source.env, spec.obs_dim, spec.act_dim);
  const int nq = spec.nq, nv = spec.nv;
  const int64_t steps = size / N;
  std::vector<float> qpos(size_t(nq) * size), qvel(size_t(nv) * size);
  std::vector<uint8_t> timeouts(size, 0), terms(size, 0);
  envs::StepBatch batch = env.MakeBatch();
  env.Reset(SeedFor(uint64_t(source.seed), "train"), &batch);
  Eigen::MatrixXf actions(A, N);
  auto mismatch = [&](int64_t row, const char* what) {
    Fail(
        "replaying the {} replay buffer: {} of row {} differs from the env's (the buffer was not "
        "made by seed {}'s train envs, or the env is not deterministic)",
        source.env, what, row, source.seed);
  };
  for (int64_t s = 0; s < steps; ++s) {
    for (int i = 0; i < N; ++i) {
      const int64_t row = s * N + i;
      if (std::memcmp(batch.obs.col(i).data(), obs.data() + row * O, sizeof(float) * O) != 0)
        mismatch(row, "the observation");
      const mjData* md = env.data(i);
      for (int k = 0; k < nq; ++k) qpos[row * nq + k] = float(md->qpos[k]);
      for (int k = 0; k < nv; ++k) qvel[row * nv + k] = float(md->qvel[k]);
      for (int k = 0; k < A; ++k) actions(k, i) = act[row * A + k];
    }
    env.Step(actions, &batch);
    for (int i = 0; i < N; ++i) {
      const int64_t row = s * N + i;
      if (batch.reward[i] != reward[row]) mismatch(row, "the reward");
      if ((batch.terminated[i] != 0) != (terminated[row] != 0)) mismatch(row, "the terminal flag");
      if (std::memcmp(batch.final_obs.col(i).data(), next_obs.data() + row * O,
                      sizeof(float) * O) != 0)
        mismatch(row, "the next observation");
      terms[row] = batch.terminated[i];
      timeouts[row] = batch.truncated[i] && !batch.terminated[i];
    }
  }

  // One env after another, each in step order.
  OfflineDataset d;
  d.size = size;
  d.obs_dim = O;
  d.act_dim = A;
  d.nq = nq;
  d.nv = nv;
  for (int i = 0; i < N; ++i)
    for (int64_t s = 0; s < steps; ++s) {
      const int64_t row = s * N + i;
      AppendRows(obs, O, row, 1, &d.observations);
      AppendRows(next_obs, O, row, 1, &d.next_observations);
      AppendRows(act, A, row, 1, &d.actions);
      AppendRows(qpos, nq, row, 1, &d.qpos);
      AppendRows(qvel, nv, row, 1, &d.qvel);
      d.rewards.push_back(reward[row]);
      d.terminals.push_back(terms[row]);
      d.timeouts.push_back(timeouts[row]);
    }
  d.metadata["afbench/num_envs"] = int64_t(N);
  d.CheckConsistent();
  return d;
}

OfflineDataset MakeLocomotionDataset(const LocomotionRecipe& recipe) {
  const TaskSpec& task = recipe.task;
  AFB_CHECK(task.family == "locomotion", "'{}' is not a locomotion task", task.name);
  const std::string root = recipe.behavior_dir.empty() ? DefaultBehaviorDir() : recipe.behavior_dir;
  const std::string dir = root + "/" + task.env;
  const std::string medium = dir + "/medium.policy", expert = dir + "/expert.policy";
  for (const std::string& p : {medium, expert}) {
    if (p == expert && task.dataset != "medium-expert") continue;
    if (!fs::exists(p))
      Fail(
          "{}: no such behavior policy; train it with datasets/behavior/train_all.sh "
          "or point --behavior-dir at a folder holding {}/{}",
          p, task.env, fs::path(p).filename().string());
  }
  OfflineDataset d;
  std::string how;
  if (task.dataset == "medium") {
    const int64_t size = recipe.size > 0 ? recipe.size : kMediumSize;
    d = Rollout(recipe, task.env, medium, "medium", size);
    how = fmt::format("D4RL medium: {} transitions sampled from the {}", size, PolicyNote(medium));
  } else if (task.dataset == "medium-replay") {
    d = MediumReplay(recipe, task, dir);
    how = fmt::format("D4RL medium-replay: the SAC replay buffer up to the {}", PolicyNote(medium));
  } else if (task.dataset == "medium-expert") {
    const int64_t cap = recipe.size > 0 ? recipe.size : kMediumExpertCap;
    // Each part is 1M (or the cap, if smaller: nothing past the cap is ever used).
    const OfflineDataset m =
        Rollout(recipe, task.env, medium, "medium", std::min(kMediumSize, cap));
    const OfflineDataset e =
        Rollout(recipe, task.env, expert, "expert", std::min(kExpertSize, cap));
    d = ConcatMediumExpert(m, e, cap);
    how = fmt::format(
        "D4RL medium-expert: the medium data ({}; 1M sampled) cut at its last episode end, then "
        "1M sampled from the {}, capped at {}",
        PolicyNote(medium), PolicyNote(expert), cap);
  } else {
    Fail("locomotion task {} has an unknown dataset kind '{}'", task.name, task.dataset);
  }
  if (task.dataset != "medium-replay") how += fmt::format("; {} parallel envs", recipe.num_envs);
  d.metadata[kMetaRecipe] = how;
  d.metadata[kMetaSeed] = int64_t(recipe.seed);
  d.metadata[kMetaTask] = task.name;
  d.metadata["algorithm"] = std::string("SAC");
  d.CheckConsistent();
  return d;
}

}  // namespace afb::data
