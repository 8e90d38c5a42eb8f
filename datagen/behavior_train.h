// `afbench behavior train`: SAC with SB3 defaults (train_every 1) through the shared online loop
// (RunOnline, resumable and bitwise-deterministic), keeping behavior policies as it goes.
//
// Folder <out>/:
//   run/                     RunOnline's run folder (config.json, progress.csv, checkpoint/)
//   snapshots/step-<k>.policy + .json   the actor at every evaluation, with its scores
//   medium.policy + .json    the first evaluation whose SAMPLED-action return (the data's policy
//                            mode) reaches the env's medium score (DefaultMediumScore)
//   <env>-medium-replay.hdf5 the replay buffer at that step in D4RL's layout (medium-replay)
//   expert.policy + .json    the best sampled-action evaluation so far (labelled with how far
//                            training had got; "training_finished" says if it is final)
//   final.policy + .json     the last evaluation, once training has finished
//   status.json              env steps done, total, and the steps medium and expert came from
//
// At every evaluation the snapshot is also run for eval_episodes episodes with sampled actions
// (eval envs seeded from SeedFor(seed, "behavior/eval") and the step); medium and expert are
// chosen on that return because datasets are sampled from the stochastic policy.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/progress.h"

namespace afb::data {

// Our decision (D4RL: "about 1/3 of expert"; medium data is expected at normalized 35-50
// halfcheetah, 35-65 hopper, 50-80 walker2d): the medium threshold as a D4RL normalized score
// (x100) of the sampled-action evaluation, hopper 50 and walker2d 65 (the middles of their
// ranges), halfcheetah 40 (5 points inside its narrower range; its evaluations vary little).
// The first noisy evaluation past a threshold tends to overstate the policy, so a threshold
// near the middle keeps the data inside the range. Negative for envs without one.
double DefaultMediumScore(const std::string& env);

struct BehaviorTrainConfig {
  std::string env;
  int64_t total_steps = 1000000;
  int seed = 0;
  int64_t eval_every = 10000;  // total_steps must be a multiple
  int eval_episodes = 10;
  int64_t checkpoint_every = 50000;
  int64_t buffer_size = 0;  // 0 = SB3's 1M (total_steps when shorter)
  int threads = 1;
  double medium_score = -1;  // < 0: DefaultMediumScore(env) (none if that is < 0 too)
  std::string out;
  std::string command;  // recorded in every sidecar
  std::string gemm;     // matrix kernel for a new run (OnlineConfig::gemm); "" = default
  // Medium-replay regeneration: stop after this step's evaluation and write the buffer there as
  // the medium-replay file, whatever the score (0: off).
  int64_t replay_at = 0;
  // Stop at the first checkpoint once the medium policy exists (the same command without it
  // continues; it is not part of the run's config).
  bool stop_at_medium = false;
  // Continue a run of fewer total_steps in `out` to total_steps (OnlineConfig::extend): the same
  // numbers as a run started with the longer total_steps.
  bool extend = false;
  ProgressBar::Mode progress = ProgressBar::Mode::kAuto;
};

struct BehaviorTrainResult {
  int64_t env_steps = 0;
  bool finished = false;     // total_steps reached
  bool stopped = false;      // stop_at_medium ended it early (resumable)
  int64_t medium_step = -1;  // -1: no medium policy yet
  int64_t expert_step = -1;
  double expert_return = 0;  // sampled-action evaluation return of expert.policy
  double wall_s = 0;
};

// Runs (or resumes) the training; rerunning the same config continues from the checkpoint.
BehaviorTrainResult TrainBehavior(const BehaviorTrainConfig& config);

// `afbench behavior select`: the expert for the data, chosen by a larger evaluation. The
// training keeps as expert the best 10-episode sampled evaluation, and the best of ~100 noisy
// evaluations overstates its policy (hopper's 140k expert scored 90 in its 10 episodes and 79
// over the 1M samples drawn from it). So the `top` snapshots by that evaluation are run again
// for `episodes` sampled-action episodes each, all on the same env seeds (SeedFor(seed,
// "behavior/select")), and the best mean return wins. Its weights go to `out` with the
// snapshot's sidecar: sampled_eval becomes the re-evaluation (the training's is kept as
// training_sampled_eval), selection and the candidates' numbers are recorded, and
// evaluated_up_to / training_finished say how far the run had got.
// For the ant-goal reacher the measure is what the data needs instead: the share of `episodes`
// antmaze-umaze episodes of the D4RL recipe (MakeAntMazeDataset, sampled actions + its noise)
// in which the ant reaches its target; ties go to the better training evaluation. The sidecar
// gets umaze_eval, and sampled_eval stays the training's.
struct ExpertSelectConfig {
  std::string run;     // a `behavior train` folder (snapshots/, status.json)
  int top = 10;        // candidates: the best snapshots by their training evaluation
  int episodes = 100;  // sampled-action episodes per candidate (run as one batch)
  uint64_t seed = 0;
  int threads = 1;
  std::string out;      // policy path to write; "" = <run>/expert-selected.policy
  std::string command;  // recorded in the sidecar
};

struct ExpertCandidate {
  int64_t step = 0;
  double training_return = 0;              // the snapshot's 10-episode sampled evaluation
  double mean_return = 0, std_return = 0;  // the re-evaluation
  double normalized_score = 0;             // of mean_return (0 without D4RL references)
  double success_rate = -1;                // ant-goal: umaze success (-1: not measured)
};

struct ExpertSelectResult {
  std::string out;
  ExpertCandidate chosen;
  std::vector<ExpertCandidate> candidates;  // in the order evaluated (best training return first)
  int64_t evaluated_up_to = 0;              // the last snapshot's step
  bool training_finished = false;
};

ExpertSelectResult SelectExpert(const ExpertSelectConfig& config);

// Paths inside a behavior folder.
std::string MediumReplayPath(const std::string& out, const std::string& env);

}  // namespace afb::data
