// afbench pretrain: trains an AFDT or AF-Imitation planner on a task's action-free dataset and
// writes it to the planner cache, keyed by (dataset hash, training config). A planner already
// in the cache is reused unless --force.
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <memory>

#include "algos/planners/planner_cache.h"
#include "datasets/cache.h"
#include "suite/cli/commands.h"
#include "suite/core/error.h"
#include "suite/core/progress.h"
#include "suite/core/timer.h"
#include "suite/tasks.h"

namespace afb::cli {
namespace {

struct PretrainArgs {
  std::string task, planner = "afdt", dataset, progress = "auto";
  int64_t updates = 50000;
  uint64_t seed = 0;
  int threads = 2;
  bool force = false;
};

ProgressBar::Mode ProgressMode(const std::string& s) {
  if (s == "auto") return ProgressBar::Mode::kAuto;
  if (s == "always") return ProgressBar::Mode::kAlways;
  if (s == "never") return ProgressBar::Mode::kNever;
  Fail("--progress must be auto, always or never (got '{}')", s);
}

void RunPretrain(const PretrainArgs& a) {
  // task, dataset and the training config
  const TaskSpec& task = FindTask(a.task);
  planners::PretrainConfig config = planners::DefaultPretrainConfig(task, a.planner);
  config.updates = a.updates;
  config.seed = a.seed;
  config.threads = a.threads;
  const std::string data_path =
      a.dataset.empty() ? data::FindDatasetFile(task.name, task.d4rl_file) : a.dataset;
  const data::ActionFreeView view = data::ReadActionFreeView(data_path);
  config.model.state_dim = view.obs_dim();
  const std::string path = planners::PlannerCachePath(
      task.name, a.planner, planners::PlannerKey(view.content_hash(), config));
  if (!a.force && std::filesystem::exists(path)) {
    const planners::PlannerFile f = planners::LoadPlannerFile(path);  // validates it
    fmt::print("{} {} planner already cached ({} checkpoints): {}\n", task.name, a.planner,
               f.checkpoints.size(), path);
    return;
  }
  fmt::print("pretraining {} on {} ({} transitions, {} trajectories, obs_dim {}): {}\n", a.planner,
             task.name, view.size(), view.num_trajectories(), view.obs_dim(), config.Describe());

  // train with a progress bar (loss = running mean over about 100 updates), write the file
  ProgressBar bar("pretrain " + a.planner, config.updates, ProgressMode(a.progress));
  double ema = 0;
  Stopwatch watch;
  std::string written;
  const planners::PlannerFile f = planners::PretrainToCache(
      task, a.planner, view, config,
      [&](int64_t step, double loss) {
        ema = step == 1 ? loss : 0.99 * ema + 0.01 * loss;
        if (step % 10 == 0 || step == config.updates)
          bar.Update(step, fmt::format("loss {:.4f}", ema));
      },
      &written);
  bar.Finish();
  const double seconds = watch.Seconds();

  // a checkpoint table
  const auto& checkpoints = f.checkpoints;
  const int best = planners::SelectCheckpoint(f);
  fmt::print("{:>8}  {:>10}  {:>10}\n", "update", "train L1", "valid L1");
  for (size_t i = 0; i < checkpoints.size(); ++i)
    fmt::print("{:>8}  {:>10.5f}  {:>10.5f}{}\n", checkpoints[i].update, checkpoints[i].train_loss,
               checkpoints[i].valid_loss,
               int(i) == best ? "  <- default (lowest validation loss)" : "");
  fmt::print("{} updates in {} ({:.1f} updates/s); planner written to {}\n", config.updates,
             FormatDuration(seconds), double(config.updates) / seconds, written);
}

}  // namespace

void AddPretrainCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "pretrain", "Pretrain an AFDT or AF-Imitation planner on a task's dataset (cached)");
  auto a = std::make_shared<PretrainArgs>();
  cmd->add_option("--task", a->task, "Task whose dataset to train on")->required();
  cmd->add_option("--planner", a->planner, "afdt | imi")->capture_default_str();
  cmd->add_option("--updates", a->updates, "Gradient updates (the paper: 50000)")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "Pretraining seed")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Threads (results do not depend on it)")
      ->capture_default_str();
  cmd->add_option("--dataset", a->dataset, "Dataset file (default: the task's file in the cache)");
  cmd->add_flag("--force", a->force, "Retrain even if the planner is cached");
  cmd->add_option("--progress", a->progress, "auto | always | never")->capture_default_str();
  cmd->callback([a] { RunPretrain(*a); });
}

}  // namespace afb::cli
