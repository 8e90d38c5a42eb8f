// The one online training loop shared by every method (CleanRL-shaped: RunOnline reads top to
// bottom). One call = one (task, method, seed) unit of work writing one run folder:
//   <run_dir>/config.json    what was asked (a different config in the folder is an error)
//   <run_dir>/progress.csv   MetricSink rows (eval/*, train/*, time/*)
//   <run_dir>/checkpoint/    agent + loop state at the last checkpoint (resume)
//   <run_dir>/events.log     one line per start, resume, checkpoint and finish
// Resuming from a checkpoint (also after SIGKILL) gives bitwise the same metric values as a run
// that was never interrupted.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "algos/online/evaluate.h"
#include "suite/core/progress.h"

namespace afb::sac {
class SacAgent;
}

namespace afb::online {

// Metric names written to progress.csv (fixed; reports and tests rely on them).
inline constexpr const char* kEvalReturn = "eval/return";
inline constexpr const char* kEvalReturnStd = "eval/return_std";
inline constexpr const char* kEvalScore = "eval/normalized_score";  // D4RL score x100
inline constexpr const char* kEvalSuccess = "eval/success_rate";
inline constexpr const char* kEvalLength = "eval/episode_length";
inline constexpr const char* kTrainEpisodeReturn = "train/episode_return";
inline constexpr const char* kTrainCriticLoss = "train/critic_loss";
inline constexpr const char* kTrainActorLoss = "train/actor_loss";
inline constexpr const char* kTrainAlpha = "train/alpha";
inline constexpr const char* kTrainQMean = "train/q_mean";
inline constexpr const char* kTimeSps = "time/env_steps_per_s";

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
  int threads = 1;                  // learner threads (over whole networks)
  double ref_min = 0, ref_max = 0;  // D4RL score references; ref_max > ref_min enables it
  std::string run_dir;
  bool overwrite = false;  // discard an existing run folder's progress
  ProgressBar::Mode progress = ProgressBar::Mode::kAuto;
  // Test hook: called after every batch of env steps with the env step count.
  std::function<void(int64_t)> on_step;
  // Called after every evaluation (before that step's checkpoint) with the env step count, the
  // evaluation and the agent (behaviour-policy snapshots use it).
  std::function<void(int64_t, const EvalResult&, const sac::SacAgent&)> on_eval;

  void Validate() const;
  std::string ToJson() const;  // config.json contents (no hooks)
};

struct OnlineResult {
  int64_t env_steps = 0;
  bool resumed = false;
  bool already_finished = false;
  EvalResult last_eval;
  double wall_s = 0;
};

OnlineResult RunOnline(const OnlineConfig& config);

}  // namespace afb::online
