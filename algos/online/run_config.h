// What one online run is: its config (the task, the method, the budget and the settings that
// change its numbers), as config.json records it, and the data it trained on. A run folder's
// config.json is compared with the one a new start or resume would write: the same run
// continues, anything else is refused (online_loop.h).
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include "algos/nn/gemm.h"
#include "algos/online/evaluate.h"
#include "algos/planners/tt_search.h"
#include "algos/sac/sac.h"
#include "core/progress.h"
#include "datasets/tasks.h"
#include "envs/env_options.h"

namespace afb::sac {
class SacAgent;
}
namespace afb::envs {
struct EnvSpec;
}

namespace afb::online {

// The data a run with a planner trained on, as its config.json records it ("data"): a resume
// whose dataset or planner differs from the recorded ones is refused.
struct RunData {
  std::string dataset_file;        // the dataset's file name (D4RL's)
  uint64_t dataset_hash = 0;       // content hash of its action-free view
  uint64_t planner_key = 0;        // planner cache key
  uint64_t planner_file_hash = 0;  // hash of the planner file's bytes
  int64_t planner_checkpoint_update = 0;
  std::string ToText() const;  // "dataset F hash H, planner key K file F update U"
};

// config.json's "format": 2 records every setting; 1 (no "format" key) is the older shape.
inline constexpr int kRunConfigFormat = 2;

struct OnlineConfig {
  // What the run trains on: a registered task ("hopper-medium": its env, dataset and score
  // references), or EnvTask("hopper") for a method without a planner on the env alone. Its name
  // labels the run in reports; config.json records name, env and score references.
  TaskSpec task;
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
  // Entropy target of the automatic alpha tuning; NaN = SB3's -|A| (null in config.json).
  double target_entropy = std::numeric_limits<double>::quiet_NaN();
  // Weight initialisation (sac::SacConfig::init).
  std::string init = "torch";
  int threads = 1;  // learner and env threads (results do not depend on it)
  // Env dynamics: MuJoCo 2.2's capsule inertias, or the older ones D4RL's data was made with.
  envs::CapsuleInertia capsule_inertia = envs::CapsuleInertia::kExact;
  // Guidance. beta: NaN = the method's default (3 for the guided methods); setting it for sac
  // is an error. The planner options are forwarded to planners::PlannerLoadOptions and name
  // which cached planner is used (`afbench pretrain` makes it): its training length (0 = the
  // default), pretraining seed, checkpoint (update count; 0 = lowest validation loss).
  // Guided methods need a task with a dataset (it keys the planner cache).
  double beta = std::numeric_limits<double>::quiet_NaN();
  int64_t planner_updates = 0;
  int64_t planner_checkpoint = 0;
  uint64_t planner_seed = 0;
  // AF-Guide and AF-Guide[SAC] only: the unscaled return-to-go their AFDT planner starts each
  // episode from (NaN: the task's, the paper's); config.json records it only when set.
  double rtg_target = std::numeric_limits<double>::quiet_NaN();
  int planner_threads = 1;  // env groups planned in parallel (results do not depend on it)
  // How many env steps planning may run behind the env (its jobs in flight); 1 = every step
  // waits for its plan. Results do not depend on it (the replay buffer waits for an r_g that a
  // batch draws before it is known).
  int planner_lag = 16;
  // AF-Guide[TT]'s beam search (af-guide-tt only; the other methods ignore it and do not record
  // it): validated, passed to the planner as its options' search and recorded in config.json as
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
  // A run's config read back from its config.json text (`path` names the file in errors): what
  // `afbench train --run-dir DIR` runs. This build's format is read, and older ones in this one
  // place: format 1 (before the "format" key) recorded capsule_inertia, target_entropy and init
  // only when not the default, and a file without "gemm" ran on Eigen. A format or key this
  // build does not know, a task or method it does not have, recorded score references, planner
  // or guide that are not what this build derives, and an AF-Guide[TT] run without its search
  // settings are refused in one line. run_dir is left empty.
  static OnlineConfig FromJson(const std::string& text, const std::string& path);
  // What makes the run, as text: config.json without the commit, the kernel and the run's data.
  std::string Identity() const;
  // The kernel a run in run_dir uses: the folder's recorded one if it holds a run, else gemm
  // (or the build's default); RunGemmBackend is it as a backend, an error when this build lacks
  // it.
  std::string RunGemm() const;
  nn::GemmBackend RunGemmBackend() const;
  // The agent of this run on an env of `spec`: the method's guidance, beta, the batch and replay
  // capacity (buffer_size, or total_steps when 0), seeded from the run seed.
  sac::SacConfig AgentConfig(const envs::EnvSpec& spec) const;
  // The training and evaluation envs' options: threads, capsule inertia.
  envs::EnvOptions TrainEnvOptions() const;
  // checkpoint_every rounded up to a multiple of eval_every (0: at the end only).
  int64_t CheckpointEvery() const;
  // events.log's line for a run's start.
  std::string StartEvent() const;
};

// The same run: configs equal in everything that makes the run (Identity), so resuming one with
// the other gives the numbers of an uninterrupted run.
bool SameRun(const OnlineConfig& a, const OnlineConfig& b);

// old's total_steps when `config` is the same run as `old` but for more steps, else 0. Extending
// must keep the replay capacity, so a run whose capacity follows total_steps (buffer_size 0)
// cannot be extended (an error).
int64_t ExtensionOf(const OnlineConfig& old, const OnlineConfig& config);

class RunLock;

// Opens config.run_dir for one writer, this run, and returns its lock: --overwrite clears the
// folder (only one afbench wrote: run_folder.h); a run marked failed, or one with another config
// (another run, other data: CheckSameData) is refused; a shorter run is continued with --extend;
// a new folder gets config_json. The checkpoint folder exists on return.
std::unique_ptr<RunLock> OpenRunFolder(const OnlineConfig& config, const std::string& config_json,
                                       const RunData* data);

// A run resumed (or extended) must train on the data it started with: its recorded dataset and
// planner (old_json's "data") are compared with `now`, and a difference names both.
void CheckSameData(const std::string& old_json, const RunData& now, const std::string& dir);

}  // namespace afb::online
