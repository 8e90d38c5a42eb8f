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
#include "envs/env_options.h"
#include "core/progress.h"
#include "algos/planners/tt_search.h"

namespace afb::sac {
class SacAgent;
}
namespace afb::planners {
struct TtPlannerOptions;
}

namespace afb::online {

// Metric names written to progress.csv (fixed; reports and tests rely on them). One row of each
// per evaluation (every eval_every env steps); train/* and time/* average over the env steps
// and updates since the previous row.
inline constexpr const char* kEvalReturn = "eval/return";               // mean episode return
inline constexpr const char* kEvalReturnStd = "eval/return_std";        // std over episodes
inline constexpr const char* kEvalScore = "eval/normalized_score";      // D4RL score x100
inline constexpr const char* kEvalSuccess = "eval/success_rate";        // maze tasks: [0, 1]
inline constexpr const char* kEvalLength = "eval/episode_length";       // mean steps
inline constexpr const char* kTrainEpisodeReturn = "train/episode_return";  // ended train eps
inline constexpr const char* kTrainCriticLoss = "train/critic_loss";    // 0.5 sum_j MSE(Q_e,j)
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
inline constexpr const char* kTimeEnvUs = "time/env_us";          // BatchedEnv::Step per env step
inline constexpr const char* kTimeEvalS = "time/eval_s";          // this evaluation

// trajectories.csv (maze2d and antmaze tasks; written atomically at the final evaluation, the
// last one the run makes): header "method,episode,step,x,y,goal_x,goal_y", one row per state
// of every evaluation episode: step 0 is the reset state, step k the state after k actions
// (the last row of an episode is the state it ended in). x, y = the agent's position
// (observation dims 0 and 1). goal_x, goal_y: for episode 0 of a method with a planner, the xy
// of the planner's target s~(k+1) planned from the state of step k (a second copy of the
// planner follows that episode with Plan/Observe; it does not act); empty otherwise and on the
// episode's last row. method = the report name ("AF-Guide[SAC]").
inline constexpr const char* kTrajectoriesHeader = "method,episode,step,x,y,goal_x,goal_y";

// The data a run with a planner trained on, as its config.json records it ("data"): a resume
// whose dataset or planner differs from the recorded ones is refused.
struct RunData {
  std::string dataset_file;        // the dataset's file name (D4RL's)
  uint64_t dataset_hash = 0;       // content hash of its action-free view
  uint64_t planner_key = 0;        // planner cache key
  uint64_t planner_file_hash = 0;  // hash of the planner file's bytes
  int64_t planner_checkpoint_update = 0;
  std::string ToText() const;      // "dataset F hash H, planner key K file F update U"
};

struct OnlineConfig {
  std::string task;            // name in reports: a task ("hopper-medium") or env ("hopper")
  std::string env;             // envs/ registry name
  std::string method = "sac";  // methods.h name
  int seed = 0;
  int64_t total_steps = 1000000;
  int num_envs = 1;               // training envs stepped together
  int64_t learning_starts = 100;  // uniform random actions before
  int train_every = 5;            // one gradient step every this many env steps (SB3: 1)
  int64_t eval_every = 10000;
  int eval_episodes = 10;
  int64_t checkpoint_every = 50000;  // rounded up to a multiple of eval_every; 0 = end only
  int64_t buffer_size = 0;           // 0 = total_steps
  int batch_size = 256;
  // Entropy target of the automatic alpha tuning; NaN = SB3's -|A|. Recorded in config.json
  // ("target_entropy") only when set, so other files are unchanged.
  double target_entropy = std::numeric_limits<double>::quiet_NaN();
  // Weight initialisation (sac::SacConfig::init). Recorded in config.json only when not "torch".
  std::string init = "torch";
  int threads = 1;                  // learner and env threads (results do not depend on it)
  // Env dynamics: MuJoCo 2.2's capsule inertias, or the older ones D4RL's data was made with.
  // Recorded in config.json ("capsule_inertia") only when legacy, so other files are unchanged.
  envs::CapsuleInertia capsule_inertia = envs::CapsuleInertia::kExact;
  double ref_min = 0, ref_max = 0;  // D4RL score references; ref_max > ref_min enables it
  // Guidance. beta: NaN = the method's default (3 for the guided methods); setting it for sac
  // is an error. The planner options are forwarded to planners::PlannerLoadOptions and name
  // which cached planner is used (`afbench pretrain` makes it): its training length (0 = the
  // default), pretraining seed, checkpoint (update count; 0 = lowest validation loss).
  // Guided methods need `task` to be a registered task (its dataset keys the planner cache).
  double beta = std::numeric_limits<double>::quiet_NaN();
  int64_t planner_updates = 0;
  int64_t planner_checkpoint = 0;
  uint64_t planner_seed = 0;
  int planner_threads = 1;  // env groups planned in parallel (results do not depend on it)
  // How many env steps planning may run behind the env (its jobs in flight); 1 = every step
  // waits for its plan. Results do not depend on it (the replay buffer waits for an r_g that a
  // batch draws before it is known).
  int planner_lag = 16;
  // AF-Guide[TT]'s beam search (af-guide-tt only; the other methods ignore it and do not record
  // it): validated, forwarded to planners::TtPlannerOptions and recorded in config.json as
  // "tt_search", so resuming with other settings is a config mismatch. The search samples from
  // a seed derived from the run seed (SeedFor(seed, "tt-search")), so plans are deterministic
  // per run and differ between seeds.
  TtSearch tt_search;
  // Bookkeeping recorded in config.json. preset is part of the run's identity (a different
  // preset in the same folder is a config mismatch); commit is not (a run resumed by a newer
  // build keeps the config.json of its start and logs the resuming commit in events.log).
  std::string preset;
  std::string commit;
  std::string run_dir;
  // The matrix-product kernel (algos/nn/gemm.h): "eigen" or "onednn"; empty = the build's
  // default. Recorded in config.json; a resumed run keeps the one it started with (a folder
  // from before the field existed ran on Eigen), so resuming stays bitwise.
  std::string gemm;
  bool overwrite = false;  // discard an existing run folder's progress
  // Continue a run folder holding a shorter run (its config equal except total_steps, fewer
  // steps) to total_steps: the same numbers as a run started with the longer total_steps, when
  // the replay capacity stays the same (so buffer_size must be explicit). Without it a longer
  // total_steps is a config mismatch.
  bool extend = false;
  ProgressBar::Mode progress = ProgressBar::Mode::kAuto;
  // Test hook: called after every batch of env steps with the env step count.
  std::function<void(int64_t)> on_step;
  // Called after every evaluation's rows are logged (before that step's checkpoint) with the env
  // step count, the evaluation and the agent (behaviour-policy snapshots use it).
  std::function<void(int64_t, const EvalResult&, const sac::SacAgent&)> on_eval;

  void Validate() const;
  double EffectiveBeta() const;  // beta, or the method's default when NaN
  // config.json contents (no hooks, no thread counts); `data`: the run's dataset and planner,
  // recorded as "data" (methods with a planner).
  std::string ToJson(const struct RunData* data = nullptr) const;
  // The kernel a run in run_dir uses: the folder's recorded one if it holds a run, else gemm
  // (or the build's default).
  std::string RunGemm() const;
};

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
