// Evaluation protocol: N deterministic episodes run as one batch, each env from a proper reset
// (Part A of facts.md: seeded eval envs, no continuation of truncated episodes).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "algos/nn/param_store.h"
#include "envs/env.h"

namespace afb::online {

struct EvalResult {
  std::vector<double> returns;  // (episodes) undiscounted return of each env's first episode
  std::vector<int> lengths;     // (episodes)
  std::vector<double> success;  // (episodes) 1 if the episode reached the goal (maze tasks)
  double mean_return = 0, std_return = 0, success_rate = 0, mean_length = 0;
};

// policy(obs (obs_dim x N), actions (act_dim x N)) writes deterministic actions.
using BatchPolicy = std::function<void(nn::CMatRef<float>, nn::MatRef<float>)>;

// Called after every batch step with what the step wrote (trajectory recording).
using StepHook = std::function<void(const envs::StepBatch&)>;

// Resets `env` with `seed` and runs every env until its first episode ends; the batch size of
// `env` is the number of episodes. The policy sees batch.obs before every step (the reset
// observations first); after_step, if set, sees the batch after every step.
EvalResult Evaluate(envs::BatchedEnv& env, uint64_t seed, const BatchPolicy& policy,
                    const StepHook& after_step = {});

}  // namespace afb::online
