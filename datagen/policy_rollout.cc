#include "datagen/policy_rollout.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "algos/sac/sac.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "envs/env.h"

namespace afb::data {
namespace {

namespace fs = std::filesystem;

// An inference-only agent for an env's dims (a one-slot buffer; only the actor is used).
std::unique_ptr<sac::SacAgent> MakeInferenceAgent(int obs_dim, int act_dim) {
  sac::SacConfig c;
  c.obs_dim = obs_dim;
  c.act_dim = act_dim;
  c.buffer_size = 1;
  c.batch_size = 1;
  return std::make_unique<sac::SacAgent>(c);
}

// One env's episode in progress (columns = steps).
struct Episode {
  std::vector<float> obs, next_obs, act, qpos, qvel, reward;
  void Clear() {
    for (auto* v : {&obs, &next_obs, &act, &qpos, &qvel, &reward}) v->clear();
  }
  int64_t length() const { return int64_t(reward.size()); }
};

}  // namespace

std::string PolicySidecarPath(const std::string& policy_path) {
  fs::path p(policy_path);
  p.replace_extension(".json");
  return p.string();
}

void SaveBehaviorPolicy(const sac::SacAgent& agent, const std::string& policy_path,
                        const nlohmann::ordered_json& info) {
  agent.SavePolicy(policy_path);
  WriteFileAtomic(PolicySidecarPath(policy_path), info.dump(2) + "\n");
}

nlohmann::json ReadPolicySidecar(const std::string& policy_path) {
  const std::string path = PolicySidecarPath(policy_path);
  if (!fs::exists(path)) Fail("{}: policy sidecar missing (expected beside {})", path, policy_path);
  try {
    return nlohmann::json::parse(ReadFile(path));
  } catch (const nlohmann::json::exception& e) {
    Fail("{}: not valid JSON ({})", path, e.what());
  }
}

BehaviorPolicy::BehaviorPolicy(const std::string& env, const std::string& policy_path)
    : env_(env), path_(policy_path) {
  const envs::EnvSpec spec = envs::MakeEnvSpec(env);
  obs_dim_ = spec.obs_dim;
  act_dim_ = spec.act_dim;
  if (!fs::exists(policy_path)) Fail("{}: policy file not found", policy_path);
  agent_ = MakeInferenceAgent(obs_dim_, act_dim_);
  agent_->LoadPolicy(policy_path);
}

BehaviorPolicy::~BehaviorPolicy() = default;

void BehaviorPolicy::Act(nn::CMatRef<float> obs, bool deterministic, Rng& rng,
                         nn::MatRef<float> actions) {
  agent_->Act(obs, deterministic, rng, actions);
}

Metadata BehaviorPolicy::D4rlPolicyMetadata() const {
  // Our actor is actor.0 (fc0), actor.1 (fc1) and the fused head actor.2 whose rows [0, A) are
  // the mean (last_fc) and rows [A, 2A) the log_std (last_fc_log_std). Weights row-major
  // (out x in), as PyTorch and rlkit store them.
  const nn::ParamStore<float>& ps = agent_->actor();
  const int A = act_dim_;
  Metadata m;
  auto put = [&](const std::string& key, const std::string& param, int row0, int rows) {
    const auto p = ps.Param(ps.Find(param).slice);
    FloatArray a;
    a.shape = p.cols() == 1 ? std::vector<int64_t>{rows} : std::vector<int64_t>{rows, p.cols()};
    for (int r = row0; r < row0 + rows; ++r)
      for (int c = 0; c < p.cols(); ++c) a.values.push_back(p(r, c));
    m["policy/" + key] = std::move(a);
  };
  const int h0 = int(ps.Find("actor.0.weight").slice.rows);
  const int h1 = int(ps.Find("actor.1.weight").slice.rows);
  put("fc0/weight", "actor.0.weight", 0, h0);
  put("fc0/bias", "actor.0.bias", 0, h0);
  put("fc1/weight", "actor.1.weight", 0, h1);
  put("fc1/bias", "actor.1.bias", 0, h1);
  put("last_fc/weight", "actor.2.weight", 0, A);
  put("last_fc/bias", "actor.2.bias", 0, A);
  put("last_fc_log_std/weight", "actor.2.weight", A, A);
  put("last_fc_log_std/bias", "actor.2.bias", A, A);
  m["policy/nonlinearity"] = std::string("relu");
  m["policy/output_distribution"] = std::string("tanh_gaussian");
  return m;
}

OfflineDataset RolloutPolicy(BehaviorPolicy& policy, const RolloutConfig& config) {
  AFB_CHECK_GT(config.size, int64_t{0}, "rollout size");
  AFB_CHECK_GT(config.num_envs, 0, "--num-envs");
  AFB_CHECK(config.env == policy.env(), "policy {} is for env {}, rollout asks for {}",
            policy.path(), policy.env(), config.env);
  envs::EnvOptions options;
  options.num_threads = config.threads;
  const int N = config.num_envs;
  envs::BatchedEnv env(config.env, N, options);
  const envs::EnvSpec& spec = env.spec();
  const int O = spec.obs_dim, A = spec.act_dim, nq = spec.nq, nv = spec.nv;
  const int64_t size = config.size;

  OfflineDataset d;
  d.size = size;
  d.obs_dim = O;
  d.act_dim = A;
  d.nq = nq;
  d.nv = nv;
  d.observations.resize(size_t(O) * size);
  d.next_observations.resize(size_t(O) * size);
  d.actions.resize(size_t(A) * size);
  d.rewards.resize(size);
  d.terminals.assign(size, 0);
  d.timeouts.assign(size, 0);
  d.qpos.resize(size_t(nq) * size);
  d.qvel.resize(size_t(nv) * size);

  std::vector<Episode> episodes(N);
  for (Episode& e : episodes) {
    const size_t reserve = size_t(std::max(1, spec.max_episode_steps));
    e.obs.reserve(reserve * O);
    e.next_obs.reserve(reserve * O);
    e.act.reserve(reserve * A);
    e.qpos.reserve(reserve * nq);
    e.qvel.reserve(reserve * nv);
    e.reward.reserve(reserve);
  }
  int64_t written = 0, num_episodes = 0;
  // Appends env i's episode (or the prefix that fits). An episode that ended gets its end
  // flag if it fits whole; a cut one gets none.
  auto flush = [&](int i, bool ended, bool terminated) {
    Episode& e = episodes[i];
    const int64_t n = std::min(e.length(), size - written);
    std::copy_n(e.obs.begin(), n * O, d.observations.begin() + written * O);
    std::copy_n(e.next_obs.begin(), n * O, d.next_observations.begin() + written * O);
    std::copy_n(e.act.begin(), n * A, d.actions.begin() + written * A);
    std::copy_n(e.qpos.begin(), n * nq, d.qpos.begin() + written * nq);
    std::copy_n(e.qvel.begin(), n * nv, d.qvel.begin() + written * nv);
    std::copy_n(e.reward.begin(), n, d.rewards.begin() + written);
    written += n;
    if (ended && n == e.length()) {
      (terminated ? d.terminals : d.timeouts)[written - 1] = 1;
      ++num_episodes;
    }
    e.Clear();
  };

  envs::StepBatch batch = env.MakeBatch();
  env.Reset(SeedFor(config.seed, "rollout/envs"), &batch);
  Rng noise(SeedFor(config.seed, "rollout/noise"));
  nn::Mat<float> actions(A, N);
  ProgressBar bar(config.label, size, config.progress);
  while (written < size) {
    // Act on every env at once; record each env's state before the step.
    policy.Act(batch.obs, config.deterministic, noise, actions);
    for (int i = 0; i < N; ++i) {
      Episode& e = episodes[i];
      const float* o = batch.obs.col(i).data();
      e.obs.insert(e.obs.end(), o, o + O);
      const float* a = actions.col(i).data();
      for (int k = 0; k < A; ++k) e.act.push_back(std::clamp(a[k], -1.0f, 1.0f));
      const mjData* md = env.data(i);
      for (int k = 0; k < nq; ++k) e.qpos.push_back(float(md->qpos[k]));
      for (int k = 0; k < nv; ++k) e.qvel.push_back(float(md->qvel[k]));
    }
    env.Step(actions, &batch);
    // Finish the step's records; episodes that ended go to the dataset in env order.
    for (int i = 0; i < N && written < size; ++i) {
      Episode& e = episodes[i];
      const float* fo = batch.final_obs.col(i).data();
      e.next_obs.insert(e.next_obs.end(), fo, fo + O);
      e.reward.push_back(batch.reward[i]);
      if (batch.terminated[i] || batch.truncated[i]) flush(i, true, batch.terminated[i] != 0);
    }
    // Near the end, the first unfinished episode that would fill the dataset is cut there.
    for (int i = 0; i < N && written < size; ++i)
      if (written + episodes[i].length() >= size) flush(i, false, false);
    bar.Update(written);
  }
  bar.Finish();

  d.metadata = policy.D4rlPolicyMetadata();
  d.metadata["algorithm"] = std::string("SAC");
  d.metadata["afbench/num_envs"] = int64_t(N);
  d.metadata["afbench/policy_file"] = fs::path(policy.path()).filename().string();
  d.metadata["afbench/actions"] =
      std::string(config.deterministic ? "deterministic tanh(mean)" : "sampled");
  d.metadata["afbench/num_episodes_complete"] = num_episodes;
  d.CheckConsistent();
  return d;
}

}  // namespace afb::data
