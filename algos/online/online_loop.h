// The one online training loop shared by every method (CleanRL-shaped: RunOnline reads top to
// bottom). One call = one (task, method, seed) unit of work writing one run folder:
//   <run_dir>/config.json       what was asked (a different config in the folder is an error)
//   <run_dir>/progress.csv      MetricSink rows (eval/*, train/*, time/*), names below
//   <run_dir>/checkpoint/       agent + loop + planner state at the last checkpoint (resume)
//   <run_dir>/events.log        one line per start, resume, checkpoint and finish
//   <run_dir>/trajectories.csv  maze tasks only, written at the final evaluation (see below)
// Resuming from a checkpoint (also after SIGKILL) gives bitwise the same metric values as a run
// that was never interrupted (time/* rows and wall_s excepted).
//
// RunOnline: setup (the planner: plan_pipeline.h; the run folder: run_config.h; envs, agent,
// buffers), resume or start (checkpoint.h), then the loop below, an evaluation with its
// progress rows every eval_every env steps and a checkpoint every checkpoint_every, and the
// final checkpoint.
//
// Per env step, for all N training envs at once (facts.md §1.7-1.10, Part A):
//   goal = planner.Plan(obs_t)                       s~(t+1), methods with a planner
//   a_t  = uniform random (t < learning_starts) or a sample of pi(.|obs_t)
//   env.Step(a_t)                                    final_obs = the real s(t+1), also on reset
//   r_g  = -||(final_obs - goal) / sigma_D||_2       sigma_D = planner.state_std()
//   planner.Observe(final_obs, r_e); buffer.Add(obs_t, a_t, r_e, final_obs, terminated, r_g)
//   planner.Reset(ended envs)
//   one gradient step for every t >= learning_starts with t % train_every == 0
// The planner's part (Plan, r_g, Observe, Reset) runs on a thread of its own, up to
// planner_lag steps behind the env, overlapping the act, env step and update; the buffer holds
// r_g as pending until it is known, and a batch that draws a pending one waits for it. Every
// number is the same as running the planner inline.
// What r_g does is the method's GuideMode (methods.h): Q_g fit to r_g with gamma 0 and an actor
// maximising min Q_e + beta Q_g (AF-Guide, [Imi], [TT]), or r_e + beta r_g as the SAC reward
// (AF-Guide[SAC]). SAC runs no planner and stores r_g = 0. Every method shares the schedule,
// the buffer and the evaluation protocol (evaluate.h).
//
// Deviations from the reference code (facts.md Part A): r_g on an episode's last step uses the
// real final observation (the reference uses the reset observation); time-limit endings
// bootstrap from the real final observation; plain SAC does not query the planner at all
// (the reference queries it and trains an unused Q_g: the same numbers, see the beta = 0 tests).
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <string>

#include "algos/online/evaluate.h"
#include "algos/online/run_config.h"

namespace afb::online {

// Metric names written to progress.csv (fixed; reports and tests rely on them). One row of each
// per evaluation (every eval_every env steps); train/* and time/* average over the env steps
// and updates since the previous row.
inline constexpr const char* kEvalReturn = "eval/return";                   // mean episode return
inline constexpr const char* kEvalReturnStd = "eval/return_std";            // std over episodes
inline constexpr const char* kEvalScore = "eval/normalized_score";          // D4RL score x100
inline constexpr const char* kEvalSuccess = "eval/success_rate";            // maze tasks: [0, 1]
inline constexpr const char* kEvalLength = "eval/episode_length";           // mean steps
inline constexpr const char* kTrainEpisodeReturn = "train/episode_return";  // ended train eps
inline constexpr const char* kTrainCriticLoss = "train/critic_loss";        // 0.5 sum_j MSE(Q_e,j)
inline constexpr const char* kTrainActorLoss = "train/actor_loss";
inline constexpr const char* kTrainAlpha = "train/alpha";               // entropy coefficient
inline constexpr const char* kTrainQMean = "train/q_mean";              // mean Q_e(s, a)
inline constexpr const char* kTrainGuideLoss = "train/guide_loss";      // MSE(Q_g, r_g); Q_g only
inline constexpr const char* kTrainGuideQMean = "train/guide_q_mean";   // mean Q_g(s, a); Q_g only
inline constexpr const char* kTrainGuideReward = "train/guide_reward";  // mean r_g; planner only
inline constexpr const char* kTimeSps = "time/env_steps_per_s";         // wall, evals included
inline constexpr const char* kTimeUpdateMs = "time/update_ms";          // per gradient step
inline constexpr const char* kTimePlannerUs = "time/planner_us";  // Plan+Observe+Reset per env step
// Time the loop waited for the planner's thread (at evaluations, for a free job slot, and in an
// update whose batch drew a pending r_g: that wait is in update_ms too).
inline constexpr const char* kTimePlannerWaitUs = "time/planner_wait_us";
inline constexpr const char* kTimeEnvUs = "time/env_us";  // BatchedEnv::Step per env step
inline constexpr const char* kTimeEvalS = "time/eval_s";  // this evaluation

struct OnlineResult {
  int64_t env_steps = 0;
  bool resumed = false;
  bool already_finished = false;
  EvalResult last_eval;
  double wall_s = 0;
};

OnlineResult RunOnline(const OnlineConfig& config);

// The guiding reward of N envs (facts.md §1.8): r_g[e] = -sqrt(sum_d ((next_obs - goal) /
// sigma)^2) over column e of next_obs and goal (obs_dim x N, column-major), summed in double.
void GuideRewards(const float* next_obs, const float* goal, std::span<const float> sigma,
                  int num_envs, float* r_g);

}  // namespace afb::online
