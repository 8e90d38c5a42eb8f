// afbench planner eval: how well a pretrained planner plans, offline, on the trajectories its
// pretraining held out (algos/planners/planner_eval.h): the mean error e = ||(s_t+1 - s~(t+1)) /
// sigma_D|| of its targets on the best-return ones, and how the mean r_g = -e of each trajectory
// correlates with its return. One line to stdout; with --out, a JSON file with every number and
// each trajectory's.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "algos/planners/planner_cache.h"
#include "algos/planners/planner_eval.h"
#include "algos/planners/planner_kinds.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/provenance.h"
#include "datasets/action_free_view.h"
#include "datasets/cache.h"
#include "datasets/tasks.h"
#include "envs/env_spec.h"
#include "suite/cli/commands.h"
#include "suite/presets.h"
#include "suite/runner.h"

namespace afb::cli {
namespace {

struct EvalArgs {
  std::string task, planner = "afdt", dataset, out;
  int64_t updates = 0, checkpoint = 0, trajectories = 0, max_steps = 0;
  uint64_t seed = 0;
  int envs = 8, threads = 1;
  double best = 0.1;
  bool sliding_cache = false;
  double rtg_target = std::numeric_limits<double>::quiet_NaN();
  runner::TtFlags tt;
};

// NaN as JSON null.
nlohmann::json Num(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(); }

void RunEval(const EvalArgs& a) {
  const TaskSpec& task = FindTask(a.task);
  const planners::PlannerKind& kind = planners::FindPlannerKind(a.planner);
  if (a.sliding_cache && kind.name == "tt")
    Fail("--sliding-cache is an AFDT / AF-Imitation option; the tt planner has none (--planner)");
  CheckRtgTargetPlanner(a.rtg_target, kind.name);
  if (a.tt.Any() && kind.name != "tt")
    Fail("{} sets the tt planner's search; this planner is {} (--planner)", a.tt.First(),
         kind.name);
  const int obs_dim = envs::MakeEnvSpec(task.env).obs_dim;
  const std::string file =
      a.dataset.empty() ? data::FindDatasetFile(task.name, task.d4rl_file) : a.dataset;
  const data::ActionFreeView view = data::ReadActionFreeView(file, obs_dim);
  planners::PlannerLoadOptions options;
  options.updates = a.updates;
  options.seed = a.seed;
  options.checkpoint = a.checkpoint;
  options.planner.sliding_cache = a.sliding_cache;
  options.planner.rtg_target = a.rtg_target;
  options.planner.threads = a.threads;
  options.tt.search = a.tt.Resolve(FindPreset("paper").tt_search);
  planners::PlannerProvenance provenance;
  const std::unique_ptr<planners::Planner> planner = planners::LoadCachedPlanner(
      task, kind.name, view, file, !a.dataset.empty(), options, &provenance);
  const int64_t update = provenance.checkpoint_update;

  const std::vector<int64_t> held_out = kind.held_out(view, a.seed);
  const std::vector<int64_t> ids = planners::SpreadByReturn(view, held_out, a.trajectories);
  const auto t0 = std::chrono::steady_clock::now();
  const planners::PlanQuality q =
      planners::EvaluatePlanQuality(*planner, view, ids, a.envs, a.max_steps, a.best);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::string setting = kind.name;
  if (kind.name == "tt") setting += " (" + options.tt.search.Describe() + ")";
  if (a.sliding_cache) setting += " (sliding cache)";
  if (!std::isnan(a.rtg_target))
    setting += fmt::format(" (return-to-go target {:g})", a.rtg_target);
  const double ms_per_step =
      q.planned_steps > 0 ? 1e3 * q.plan_seconds / static_cast<double>(q.planned_steps) : NAN;
  fmt::print(
      "{} checkpoint {} on {}: {} of {} held-out trajectories, {} planned steps ({} at a time); "
      "error {:.3f} on the best {} by return, {:.3f} on all; mean r_g against return: Pearson "
      "{:.3f}, Spearman {:.3f}; {:.3f} ms per planned step ({:.1f} s)\n",
      setting, update, task.name, ids.size(), held_out.size(), q.planned_steps, a.envs,
      q.error_best, q.best_count, q.error_all, q.pearson, q.spearman, ms_per_step, wall);
  if (a.out.empty()) return;

  nlohmann::json j;
  j["task"] = task.name;
  j["commit"] = SourceCommit();
  j["dataset"] = file;
  j["dataset_hash"] = fmt::format("{:016x}", view.content_hash());
  j["planner"] = kind.name;
  j["planner_key"] = fmt::format("{:016x}", provenance.planner_key);
  j["planner_file_hash"] = fmt::format("{:016x}", provenance.planner_file_hash);
  j["checkpoint_update"] = update;
  j["pretrain_seed"] = a.seed;
  j["setting"] = setting;
  j["held_out_trajectories"] = held_out.size();
  j["trajectories"] = ids.size();
  j["max_steps"] = a.max_steps;
  j["envs"] = a.envs;
  j["threads"] = a.threads;
  j["planned_steps"] = q.planned_steps;
  j["best_fraction"] = a.best;
  j["best_count"] = q.best_count;
  j["error_best"] = Num(q.error_best);
  j["error_all"] = Num(q.error_all);
  j["pearson_rg_return"] = Num(q.pearson);
  j["spearman_rg_return"] = Num(q.spearman);
  j["ms_per_planned_step"] = Num(ms_per_step);
  j["wall_s"] = wall;
  nlohmann::json per = nlohmann::json::array();
  for (const planners::TrajectoryPlanError& r : q.trajectories)
    per.push_back({{"trajectory", r.trajectory},
                   {"return", r.episode_return},
                   {"steps", r.steps},
                   {"mean_error", Num(r.mean_error)}});
  j["per_trajectory"] = per;
  const std::filesystem::path out(a.out);
  if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
  WriteFileAtomic(a.out, j.dump(2) + "\n");
  fmt::print("wrote {}\n", a.out);
}

}  // namespace

void AddPlannerEvalCommand(CLI::App* planner_cmd) {
  CLI::App* cmd = planner_cmd->add_subcommand(
      "eval",
      "A planner's targets against the real next states of the trajectories its pretraining "
      "held out: the error on the best-return ones, and how r_g correlates with return");
  auto a = std::make_shared<EvalArgs>();
  cmd->add_option("--task", a->task, "Task whose dataset the planner was trained on")->required();
  cmd->add_option("--planner", a->planner, "afdt | imi | tt")->capture_default_str();
  cmd->add_option("--dataset", a->dataset,
                  "Dataset file the planner was trained on (default: the task's in the cache)");
  cmd->add_option("--updates", a->updates, "The planner's training length (default 50000)")
      ->check(IntRange(1, 100000000));
  cmd->add_option("--seed", a->seed, "The planner's pretraining seed")->capture_default_str();
  cmd->add_option("--checkpoint", a->checkpoint,
                  "The planner checkpoint's update (default: lowest validation loss)")
      ->check(IntRange(1, 100000000));
  cmd->add_option("--trajectories", a->trajectories,
                  "Held-out trajectories to plan along, at evenly spaced ranks of their return "
                  "(default: all)")
      ->check(IntRange(1, 100000000));
  cmd->add_option("--max-steps", a->max_steps,
                  "Planned steps per trajectory at most (default: all)")
      ->check(IntRange(1, 100000000));
  cmd->add_option("--best", a->best, "Fraction of them, by return, the best-return error is over")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--envs", a->envs, "Trajectories planned at a time (the planner's batch)")
      ->check(IntRange(1, 4096))
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "Planner threads")
      ->check(IntRange(1, 1024))
      ->capture_default_str();
  cmd->add_flag("--sliding-cache", a->sliding_cache,
                "AFDT / AF-Imitation: keep every block's cached keys and values as the window "
                "slides (faster, approximate)");
  cmd->add_option("--rtg-target", a->rtg_target,
                  "AFDT: the return-to-go each trajectory starts from, unscaled (default: the "
                  "task's, the paper's)")
      ->check(FiniteNumber());
  AddTtFlags(cmd, &a->tt, "the paper preset's");
  cmd->add_option("--out", a->out, "JSON file for every number and each trajectory's");
  cmd->callback([a] { RunEval(*a); });
}

}  // namespace afb::cli
