// Behavior policies and batched rollouts of them into D4RL-layout datasets (facts.md §2.1, §2.5).
//
// A behavior policy is a SAC actor (2x256 ReLU, tanh-Gaussian) saved by `afbench behavior
// train`: the weight file is SacAgent::SavePolicy's (magic AFBSACPI, version, checksum), and a
// JSON sidecar beside it (<stem>.json for <stem>.policy) records its evaluation scores, env
// steps, the exact command, seed and git commit.
//
// A rollout steps num_envs envs together; the actor runs once per step on the whole batch and
// actions are SAMPLED from the stochastic policy, as D4RL's data was. Each env collects whole
// episodes; finished episodes are appended in the order they end (env step, then env index),
// and the episode that crosses `size` is cut there with no end flag, like the unfinished last
// episode of D4RL's files (D4RL's splitter drops it). Everything comes from SeedFor(seed, ...)
// streams, so the data does not depend on the thread count.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "algos/nn/param_store.h"
#include "core/progress.h"
#include "core/rng.h"
#include "datasets/offline_dataset.h"

namespace afb::sac {
class SacAgent;
}

namespace afb::data {

// The sidecar of a policy file: "dir/medium.policy" -> "dir/medium.json".
std::string PolicySidecarPath(const std::string& policy_path);

// Writes the agent's actor as <policy_path> and `info` as its sidecar (both atomically).
void SaveBehaviorPolicy(const sac::SacAgent& agent, const std::string& policy_path,
                        const nlohmann::ordered_json& info);

// Reads a sidecar; throws afb::Error naming the file if it is missing or not JSON.
nlohmann::json ReadPolicySidecar(const std::string& policy_path);

class BehaviorPolicy {
 public:
  // Loads the actor for env `env`'s dims; throws one afb::Error line on a missing, corrupt or
  // mismatched file.
  BehaviorPolicy(const std::string& env, const std::string& policy_path);
  ~BehaviorPolicy();
  BehaviorPolicy(const BehaviorPolicy&) = delete;
  BehaviorPolicy& operator=(const BehaviorPolicy&) = delete;

  // obs (obs_dim x N) -> actions (act_dim x N) in [-1, 1]: tanh(mean) if deterministic, else a
  // tanh-squashed Gaussian sample with A*N normals from rng.
  void Act(nn::CMatRef<float> obs, bool deterministic, Rng& rng, nn::MatRef<float> actions);

  const std::string& env() const { return env_; }
  const std::string& path() const { return path_; }
  int obs_dim() const { return obs_dim_; }
  int act_dim() const { return act_dim_; }
  // D4RL's metadata/policy/* arrays (fc0, fc1, last_fc, last_fc_log_std: weight, bias) plus
  // nonlinearity and output_distribution, as rlkit's policies are stored.
  Metadata D4rlPolicyMetadata() const;

 private:
  std::string env_, path_;
  int obs_dim_ = 0, act_dim_ = 0;
  std::unique_ptr<sac::SacAgent> agent_;
};

struct RolloutConfig {
  std::string env;
  int64_t size = 1000000;      // transitions
  uint64_t seed = 0;           // envs: SeedFor(seed, "rollout/envs"); noise: "rollout/noise"
  int num_envs = 64;           // envs stepped together (and the actor's batch)
  int threads = 1;             // env threads
  bool deterministic = false;  // tanh(mean) instead of samples (D4RL sampled)
  std::string label = "rollout";
  ProgressBar::Mode progress = ProgressBar::Mode::kAuto;
};

// Rolls `policy` out into `size` transitions with observations, next_observations, actions,
// rewards, terminals, timeouts and infos/qpos, infos/qvel (the state each observation was
// taken in). Metadata: algorithm "SAC", the D4RL policy arrays, and afbench/num_envs; the
// caller adds recipe, seed, task and iteration.
OfflineDataset RolloutPolicy(BehaviorPolicy& policy, const RolloutConfig& config);

}  // namespace afb::data
