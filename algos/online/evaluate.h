// Evaluation protocol: N deterministic episodes run as one batch, each env from a proper reset
// (Part A of facts.md: seeded eval envs, no continuation of truncated episodes).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "algos/nn/param_store.h"
#include "envs/env.h"

namespace afb::planners {
class Planner;
}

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

// trajectories.csv (maze2d and antmaze tasks; written atomically at the final evaluation, the
// last one the run makes): header "method,episode,step,x,y,goal_x,goal_y", one row per state
// of every evaluation episode: step 0 is the reset state, step k the state after k actions
// (the last row of an episode is the state it ended in). x, y = the agent's position
// (observation dims 0 and 1). goal_x, goal_y: for episode 0 of a method with a planner, the xy
// of the planner's target s~(k+1) planned from the state of step k (a second copy of the
// planner follows that episode with Plan/Observe; it does not act); empty otherwise and on the
// episode's last row. method = the report name ("AF-Guide[SAC]").
inline constexpr const char* kTrajectoriesHeader = "method,episode,step,x,y,goal_x,goal_y";

// Evaluate, recording every episode's path as the text of trajectories.csv in *csv, and for
// episode 0 the targets of `planner` (nullptr: none; method_name fills the method column).
// The planner is the training one, allocated for num_train_envs: its state is set aside, it
// follows eval env 0 alone (Plan and Observe; it does not act), then its state is restored
// exactly (the Planner checkpoint contract), so training goes on as if nothing had happened.
EvalResult EvaluateWithPaths(envs::BatchedEnv& env, uint64_t seed, const BatchPolicy& policy,
                             planners::Planner* planner, int num_train_envs,
                             const std::string& method_name, std::string* csv);

}  // namespace afb::online
