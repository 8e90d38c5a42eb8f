// afbench behavior train: SAC (SB3 defaults, one gradient step per env step) on any env of the
// registry, keeping behavior policies: medium (locomotion), expert (best so far), final.
// Rerunning the same command continues from the checkpoint (datagen/behavior_train.h).
// afbench behavior select: the expert re-chosen from a run's snapshots by a larger evaluation.
#include <fmt/format.h>

#include <memory>

#include "core/error.h"
#include "datagen/behavior_train.h"
#include "envs/env_spec.h"
#include "suite/cli/commands.h"

namespace afb::cli {
namespace {

struct BehaviorArgs {
  data::BehaviorTrainConfig c;
  std::string progress = "auto";
  bool medium_score_set = false;
};

ProgressBar::Mode ParseMode(const std::string& s) {
  if (s == "auto") return ProgressBar::Mode::kAuto;
  if (s == "always") return ProgressBar::Mode::kAlways;
  if (s == "never") return ProgressBar::Mode::kNever;
  Fail("--progress must be auto, always or never (got '{}')", s);
}

}  // namespace

void AddBehaviorCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("behavior", "Behavior policies for dataset generation");
  cmd->require_subcommand(1);
  CLI::App* train = cmd->add_subcommand(
      "train", "SAC (SB3 defaults, train_every 1) keeping medium/expert/final policies; resumes");
  auto a = std::make_shared<BehaviorArgs>();
  data::BehaviorTrainConfig& c = a->c;
  train->add_option("--env", c.env, "Env (see `afbench list`)")->required();
  train->add_option("--steps", c.total_steps, "Env steps")->capture_default_str();
  train->add_option("--seed", c.seed, "Run seed")->capture_default_str();
  train->add_option("--eval-every", c.eval_every, "Env steps between evaluations")
      ->capture_default_str();
  train->add_option("--eval-episodes", c.eval_episodes, "Episodes per evaluation")
      ->capture_default_str();
  train->add_option("--checkpoint-every", c.checkpoint_every, "Env steps between checkpoints")
      ->capture_default_str();
  train
      ->add_option("--medium-score", c.medium_score,
                   "Medium threshold, D4RL normalized score of the sampled-action evaluation "
                   "(default: halfcheetah 40, hopper 50, walker2d 65; none for other envs)")
      ->check(CLI::NonNegativeNumber);
  train->add_flag("--stop-at-medium", c.stop_at_medium,
                  "Stop at the first checkpoint after the medium policy (rerun without it to "
                  "continue)");
  train->add_option("--out", c.out, "Output folder (default runs/behavior/<env>/seed-<k>)");
  train->add_flag("--extend", c.extend,
                  "Continue a finished (or interrupted) shorter run in --out to --steps; the "
                  "same numbers as one run of --steps");
  train->add_option("--threads", c.threads, "Learner and env threads")->capture_default_str();
  train->add_option("--progress", a->progress, "auto | always | never")->capture_default_str();
  train->callback([a] {
    data::BehaviorTrainConfig c = a->c;
    c.env = envs::MakeEnvSpec(c.env).name;  // validates the name
    if (c.out.empty()) c.out = fmt::format("runs/behavior/{}/seed-{}", c.env, c.seed);
    c.progress = ParseMode(a->progress);
    // The canonical command line (every option that shapes the run) goes into the sidecars.
    c.command = fmt::format(
        "afbench behavior train --env {} --steps {} --seed {} --eval-every {} --eval-episodes {} "
        "--checkpoint-every {}{} --out {} --threads {}",
        c.env, c.total_steps, c.seed, c.eval_every, c.eval_episodes, c.checkpoint_every,
        c.medium_score >= 0 ? fmt::format(" --medium-score {}", c.medium_score) : "", c.out,
        c.threads);
    const data::BehaviorTrainResult r = data::TrainBehavior(c);
    fmt::print(
        "{}: {} of {} env steps{}{} in {:.1f} s; medium policy: {}; expert (best so far): {}\n",
        c.out, r.env_steps, c.total_steps, r.finished ? " (finished)" : "",
        r.stopped ? " (stopped at medium; rerun without --stop-at-medium to continue)" : "",
        r.wall_s, r.medium_step >= 0 ? fmt::format("step {}", r.medium_step) : "none yet",
        r.expert_step >= 0
            ? fmt::format("step {}, sampled return {:.1f}", r.expert_step, r.expert_return)
            : "none");
  });

  CLI::App* select = cmd->add_subcommand("select",
                                         "Re-evaluate a run's best snapshots with more episodes "
                                         "(ant-goal: umaze success) and write the best");
  auto sc = std::make_shared<data::ExpertSelectConfig>();
  select->add_option("--run", sc->run, "A `behavior train` folder")->required();
  select
      ->add_option("--top", sc->top,
                   "Snapshots re-evaluated: the best by their training evaluation")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  select->add_option("--episodes", sc->episodes, "Sampled-action episodes per snapshot")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  select->add_option("--seed", sc->seed, "Seed of the evaluation episodes")->capture_default_str();
  select->add_option("--threads", sc->threads, "Env threads")->capture_default_str();
  select->add_option("--out", sc->out,
                     "Policy file to write (default <run>/expert-selected.policy)");
  select->callback([sc] {
    data::ExpertSelectConfig c = *sc;
    c.command =
        fmt::format("afbench behavior select --run {} --top {} --episodes {} --seed {}{}", c.run,
                    c.top, c.episodes, c.seed, c.out.empty() ? "" : " --out " + c.out);
    const data::ExpertSelectResult r = data::SelectExpert(c);
    for (const data::ExpertCandidate& k : r.candidates) {
      const std::string measured =
          k.success_rate >= 0
              ? fmt::format("umaze success {:.0f}% of {}", 100 * k.success_rate, c.episodes)
              : fmt::format("{} episodes {:9.1f} +- {:7.1f} (score {:.1f})", c.episodes,
                            k.mean_return, k.std_return, k.normalized_score);
      fmt::print("step {:>8}: training evaluation {:9.1f}, {}{}\n", k.step, k.training_return,
                 measured, k.step == r.chosen.step ? "  <- chosen" : "");
    }
    fmt::print("wrote {}: snapshot step {} ({} of the run's steps evaluated{})\n", r.out,
               r.chosen.step, r.evaluated_up_to, r.training_finished ? ", training finished" : "");
  });
}

}  // namespace afb::cli
