// afbench pretrain: trains an AFDT, AF-Imitation or AFTT planner on a task's action-free dataset
// and writes it to the planner cache, keyed by (dataset hash, training config). A planner already
// in the cache is reused unless --force. While it trains, its state is kept beside the planner
// file; SIGTERM or SIGINT saves it at the current update and stops (exit 3), and the same command
// resumes from it to the same planner (algos/planners/pretrain_state.h); --force starts from
// update 0. A second process asked for the same planner waits for the first (a lock beside the
// planner file). --record FILE writes what the call did as JSON, for a parent process to read
// (suite/runner.cc): whether it found the planner cached, the update it resumed at, its seconds.
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "algos/planners/planner_kinds.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/file_lock.h"
#include "core/progress.h"
#include "core/stop_signals.h"
#include "core/timer.h"
#include "datasets/cache.h"
#include "datasets/tasks.h"
#include "envs/env_spec.h"
#include "suite/cli/commands.h"

namespace afb::cli {
namespace {

struct PretrainArgs {
  std::string task, planner = "afdt", dataset, progress = "auto", record;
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

// Prints the checkpoint table and the summary line.
// `updates` is the count this process ran (a resumed pretraining ran only the rest).
void PrintCheckpoints(const std::vector<planners::Checkpoint>& checkpoints, int best,
                      const char* loss, int64_t updates, double seconds,
                      const std::string& written) {
  fmt::print("{:>8}  {:>10}  {:>10}\n", "update", fmt::format("train {}", loss),
             fmt::format("valid {}", loss));
  for (size_t i = 0; i < checkpoints.size(); ++i)
    fmt::print("{:>8}  {:>10.5f}  {:>10.5f}{}\n", checkpoints[i].update, checkpoints[i].train_loss,
               checkpoints[i].valid_loss,
               int(i) == best ? "  <- default (lowest validation loss)" : "");
  fmt::print("{} updates in {} ({:.2f} updates/s); planner written to {}\n", updates,
             FormatDuration(seconds), double(updates) / seconds, written);
}

// The --record file: `resumed_from` is the update this call's training started after (0: from
// the start; `updates` when it ran none), `seconds` the time of its training.
void WriteCallRecord(const PretrainArgs& a, const std::string& planner_file, bool cached,
                     int64_t resumed_from, double seconds) {
  if (a.record.empty()) return;
  nlohmann::ordered_json j;
  j["planner_file"] = planner_file;
  j["cached"] = cached;
  j["updates"] = a.updates;
  j["resumed_from_update"] = resumed_from;
  j["seconds"] = seconds;
  WriteFileAtomic(a.record, j.dump(2) + "\n");
}

void RunPretrain(const PretrainArgs& a) {
  const TaskSpec& task = FindTask(a.task);
  const planners::PlannerKind& kind = planners::FindPlannerKind(a.planner);
  const planners::PretrainRequest request{
      .updates = a.updates, .seed = a.seed, .threads = a.threads, .state = {.restart = a.force}};
  const std::string data_path =
      a.dataset.empty() ? data::FindDatasetFile(task.name, task.d4rl_file) : a.dataset;
  const data::ActionFreeView view =
      data::ReadActionFreeView(data_path, envs::MakeEnvSpec(task.env).obs_dim);
  const std::string path = planners::CachedPlannerPath(task, kind, view, request);
  // one process trains a planner at a time: a second one of the same key waits for the first,
  // then finds the planner cached (or resumes the state a stopped first one kept)
  FileLock lock(path + ".lock", FileLock::Mode::kTry);
  if (!lock.held()) {
    fmt::print("waiting for another afbench process (pid {}) pretraining this planner ({})\n",
               lock.holder(), path);
    std::fflush(stdout);
    lock = FileLock(path + ".lock", FileLock::Mode::kWait);
  }
  if (!a.force && std::filesystem::exists(path)) {
    const size_t n = planners::LoadPlannerFile(path, kind.name).checkpoints.size();  // validates it
    fmt::print("{} {} planner already cached ({} checkpoints): {}\n", task.name, kind.name, n,
               path);
    WriteCallRecord(a, path, /*cached=*/true, 0, 0);
    return;
  }
  fmt::print("pretraining {} on {} ({} transitions, {} trajectories, obs_dim {}): {}\n", kind.name,
             task.name, view.size(), view.num_trajectories(), view.obs_dim(),
             kind.train_config(task, view.obs_dim(), request));
  std::fflush(stdout);  // before the training: a log shows what runs

  // SIGTERM / SIGINT from here on save the training state and stop; first, so that every thread
  // the training starts has them blocked (core/stop_signals.h)
  const StopSignals stop_signals;
  // train with a progress bar (loss = running mean over about 100 updates), write the file
  ProgressBar bar("pretrain " + kind.name, a.updates, ProgressMode(a.progress));
  double ema = 0;
  int64_t first = -1;  // the first update this process ran (past 1 when resumed)
  Stopwatch watch;
  std::string written;
  auto progress = [&](int64_t step, double loss) {
    if (first < 0) {
      first = step;
      bar.StartAt(step - 1);
    }
    ema = step == first ? loss : 0.99 * ema + 0.01 * loss;
    if (step % 10 == 0 || step == a.updates) bar.Update(step, fmt::format("loss {:.4f}", ema));
  };
  const std::vector<planners::Checkpoint> cks =
      kind.pretrain(task, view, request, progress, &written);
  bar.Finish();
  const double seconds = watch.Seconds();
  PrintCheckpoints(cks, planners::SelectCheckpoint(cks, task.name, kind.name), kind.loss.c_str(),
                   first < 0 ? 0 : a.updates - first + 1, seconds, written);
  WriteCallRecord(a, written, /*cached=*/false, first < 0 ? a.updates : first - 1, seconds);
}

}  // namespace

void AddPretrainCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "pretrain", "Pretrain an AFDT, AF-Imitation or AFTT planner on a task's dataset (cached)");
  auto a = std::make_shared<PretrainArgs>();
  cmd->add_option("--task", a->task, "Task whose dataset to train on")->required();
  cmd->add_option("--planner", a->planner, "afdt | imi | tt")->capture_default_str();
  cmd->add_option("--updates", a->updates, "Gradient updates (the paper: 50000)")
      ->check(IntRange(1, 100000000))
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "Pretraining seed")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Threads (results do not depend on it)")
      ->check(IntRange(1, 1024))
      ->capture_default_str();
  cmd->add_option("--dataset", a->dataset, "Dataset file (default: the task's file in the cache)");
  cmd->add_flag("--force", a->force,
                "Retrain from update 0 even if the planner is cached or a stopped pretraining "
                "left its state");
  cmd->add_option("--progress", a->progress, "auto | always | never")->capture_default_str();
  cmd->add_option("--record", a->record,
                  "Write what this call did to FILE as JSON: whether the planner was cached, the "
                  "update it resumed at, its seconds");
  cmd->callback([a] { RunPretrain(*a); });
}

}  // namespace afb::cli
