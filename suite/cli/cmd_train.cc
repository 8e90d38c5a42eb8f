// afbench train: one (task or env, method, seed) online run, the unit of work that `run` and
// `sweep` schedule. Resumes from the run folder's checkpoint when there is one.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <set>

#include "algos/online/methods.h"
#include "algos/online/online_loop.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/provenance.h"
#include "datasets/tasks.h"
#include "envs/env_spec.h"
#include "suite/cli/commands.h"
#include "suite/presets.h"
#include "suite/runner.h"

namespace afb::cli {
namespace {

struct TrainArgs {
  std::string task, env, method = "sac", run_dir, progress = "auto", capsule_inertia = "exact";
  online::OnlineConfig c;
  runner::TtFlags tt;
};

ProgressBar::Mode ParseProgress(const std::string& s) {
  if (s == "auto") return ProgressBar::Mode::kAuto;
  if (s == "always") return ProgressBar::Mode::kAlways;
  if (s == "never") return ProgressBar::Mode::kNever;
  Fail("--progress must be auto, always or never (got '{}')", s);
}

// Flags that leave a run's numbers alone: all `train --run-dir DIR` takes beside DIR.
const std::set<std::string> kHostFlags = {"--threads", "--planner-threads", "--planner-lag",
                                          "--progress", "--commit"};

void Report(const online::OnlineConfig& c, const online::OnlineResult& r) {
  if (r.already_finished) {
    fmt::print("{}: already finished ({} env steps); pass --overwrite to run it again\n", c.run_dir,
               r.env_steps);
    return;
  }
  fmt::print("{}: {} env steps in {:.1f} s{}; last eval return {:.2f} (± {:.2f})\n", c.run_dir,
             r.env_steps, r.wall_s, r.resumed ? " (resumed)" : "", r.last_eval.mean_return,
             r.last_eval.std_return);
}

}  // namespace

void AddTrainCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "train", "One online run (task or env, method, seed); resumes from its checkpoint");
  auto a = std::make_shared<TrainArgs>();
  online::OnlineConfig& c = a->c;
  auto* task = cmd->add_option("--task", a->task, "Task (its env and D4RL score references)");
  auto* env = cmd->add_option("--env", a->env, "Env, for runs without a dataset (see `list`)");
  task->excludes(env);
  cmd->add_option("--method", a->method,
                  "sac | af-guide | af-guide-sac | af-guide-imi | af-guide-tt")
      ->capture_default_str();
  cmd->add_option("--seed", c.seed, "Run seed (everything is seeded from it)")
      ->capture_default_str();
  cmd->add_option("--steps", c.total_steps, "Env steps")
      ->check(IntRange(1, 10000000000))
      ->capture_default_str();
  cmd->add_option("--train-every", c.train_every,
                  "One gradient step every N env steps (SB3: 1; "
                  "AF-Guide's code: 5)")
      ->check(IntRange(1, 1000))
      ->capture_default_str();
  cmd->add_option("--learning-starts", c.learning_starts, "Random-action steps before learning")
      ->check(IntRange(0, 10000000000))
      ->capture_default_str();
  cmd->add_option("--eval-every", c.eval_every, "Env steps between evaluations")
      ->check(IntRange(1, 10000000000))
      ->capture_default_str();
  cmd->add_option("--eval-episodes", c.eval_episodes, "Deterministic episodes per evaluation")
      ->check(IntRange(1, 10000))
      ->capture_default_str();
  cmd->add_option("--checkpoint-every", c.checkpoint_every,
                  "Env steps between checkpoints (0: end)")
      ->check(IntRange(0, 10000000000))
      ->capture_default_str();
  cmd->add_option("--num-envs", c.num_envs, "Training envs stepped together")
      ->check(IntRange(1, 4096))
      ->capture_default_str();
  cmd->add_option("--batch-size", c.batch_size, "SAC batch size")
      ->check(IntRange(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--buffer-size", c.buffer_size, "Replay capacity (0: --steps)")
      ->check(IntRange(0, 10000000000))
      ->capture_default_str();
  cmd->add_option("--target-entropy", c.target_entropy,
                  "Entropy target of the automatic alpha tuning (default: SB3's -|A|)")
      ->check([](const std::string& v) {
        const double x = std::strtod(v.c_str(), nullptr);
        return std::isfinite(x) && x != 0
                   ? std::string()
                   : "must be a finite, non-zero number (leave it out for -|A|)";
      });
  cmd->add_option("--init", c.init,
                  "Weight initialisation: torch (PyTorch's default, as SB3) | orthogonal")
      ->capture_default_str()
      ->check(CLI::IsMember({"torch", "orthogonal"}));
  cmd->add_option("--threads", c.threads, "Learner and env threads")
      ->check(IntRange(1, 1024))
      ->capture_default_str();
  cmd->add_option("--capsule-inertia", a->capsule_inertia,
                  "exact (MuJoCo 2.2's) | legacy (MuJoCo <= 2.1.1's, as D4RL's data had)")
      ->capture_default_str();
  cmd->add_option("--beta", c.beta, "Guidance weight beta (default: the method's, 3)")
      ->check(FiniteNumber());
  cmd->add_option("--planner-updates", c.planner_updates,
                  "Which cached planner: its pretraining length (0: the default)")
      ->check(IntRange(0, 100000000))
      ->capture_default_str();
  cmd->add_option("--planner-seed", c.planner_seed, "Which cached planner: its pretraining seed")
      ->capture_default_str();
  cmd->add_option("--planner-checkpoint", c.planner_checkpoint,
                  "Planner checkpoint by update count (0: lowest validation loss)")
      ->check(IntRange(0, 100000000))
      ->capture_default_str();
  cmd->add_option("--rtg-target", c.rtg_target,
                  "AF-Guide, AF-Guide[SAC]: the return-to-go the AFDT planner starts each episode "
                  "from, unscaled (default: the task's, the paper's)")
      ->check(FiniteNumber());
  cmd->add_option("--planner-threads", c.planner_threads, "Planner threads (env groups)")
      ->check(IntRange(1, 1024))
      ->capture_default_str();
  cmd->add_option("--planner-lag", c.planner_lag,
                  "Env steps the planner may run behind the env (1: wait every "
                  "step; results "
                  "do not depend on it)")
      ->check(IntRange(1, 1024))
      ->capture_default_str();
  AddTtFlags(cmd, &a->tt, "--preset's, else the paper's");
  cmd->add_option("--preset", c.preset,
                  "Budget preset the run belongs to (recorded; gives the AF-Guide[TT] search)");
  cmd->add_option("--commit", c.commit, "Source commit to record (default: this checkout's)");
  cmd->add_option("--run-dir", a->run_dir,
                  "Run folder (default runs/<task>/<method>/seed-<k>); without --task or --env, "
                  "runs the run its config.json describes");
  cmd->add_flag("--overwrite", c.overwrite, "Replace an existing run folder");
  cmd->add_flag("--extend", c.extend,
                "Continue a shorter run in the folder to --steps (needs an explicit "
                "--buffer-size, kept from its start)");
  cmd->add_option("--progress", a->progress, "auto | always | never")->capture_default_str();
  cmd->callback([a, cmd] {
    // `train --run-dir DIR` alone continues the run DIR/config.json describes: the run contract
    // the parent of `run` and `sweep` cells writes. Only the flags that do not change the run's
    // numbers may come with it.
    if (a->task.empty() && a->env.empty() && !a->run_dir.empty() &&
        std::filesystem::exists(a->run_dir + "/config.json")) {
      for (const CLI::Option* o : cmd->get_options())
        if (o->count() > 0 && o->get_name() != "--run-dir" && !kHostFlags.count(o->get_name()))
          Fail(
              "{}: the run in {} takes its settings from its config.json; only {} may come "
              "with --run-dir",
              o->get_name(), a->run_dir, fmt::join(kHostFlags, ", "));
      online::OnlineConfig c = online::OnlineConfig::FromJson(ReadFile(a->run_dir + "/config.json"),
                                                              a->run_dir + "/config.json");
      c.run_dir = a->run_dir;
      c.threads = a->c.threads;
      c.planner_threads = a->c.planner_threads;
      c.planner_lag = a->c.planner_lag;
      c.progress = ParseProgress(a->progress);
      c.commit = a->c.commit.empty() ? SourceCommit() : a->c.commit;
      Report(c, online::RunOnline(c));
      return;
    }
    online::OnlineConfig c = a->c;
    if (a->task.empty() == a->env.empty())
      Fail("train needs --task T or --env E (or --run-dir DIR of a run with a config.json)");
    c.task = !a->task.empty() ? FindTask(a->task)
                              : EnvTask(envs::MakeEnvSpec(a->env).name);  // validates the name
    const online::MethodSpec& m = online::FindMethod(a->method);
    c.method = m.cli_name;
    c.run_dir = a->run_dir.empty()
                    ? fmt::format("runs/{}/{}/seed-{}", c.task.name, m.cli_name, c.seed)
                    : a->run_dir;
    c.progress = ParseProgress(a->progress);
    if (a->capsule_inertia == "legacy")
      c.capsule_inertia = envs::CapsuleInertia::kLegacy;
    else if (a->capsule_inertia != "exact")
      Fail("--capsule-inertia must be exact or legacy (got '{}')", a->capsule_inertia);
    // AF-Guide[TT]'s search: the preset's (the paper's without one), the flags given over it
    if (a->tt.Any() && m.planner != online::PlannerKind::kTrajectory)
      Fail("{} sets AF-Guide[TT]'s beam search; method {} has none (--method af-guide-tt)",
           a->tt.First(), m.report_name);
    const TtSearch base = c.preset.empty() ? TtSearch{} : FindPreset(c.preset).tt_search;
    c.tt_search = m.planner == online::PlannerKind::kTrajectory ? a->tt.ResolveFor(base, c.task)
                                                                : a->tt.Resolve(base);
    if (c.commit.empty()) c.commit = SourceCommit();
    Report(c, online::RunOnline(c));
  });
}

}  // namespace afb::cli
