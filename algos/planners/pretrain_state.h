// Planner pretraining that survives a stop: the whole training state on disk beside the planner
// file, and the training loop of every kind that writes it and resumes from it.
//
// While a pretraining runs, its state is written atomically to <planner file>.state
// (PretrainStatePath) right after every checkpoint and at most `save_seconds` after the last
// save. On SIGTERM or SIGINT (core/stop_signals.h) it is written at the current update and the
// pretraining stops with afb::Interrupted, saying that the same command resumes it. The same
// pretraining started again (same cache key and training config text) prints one line,
// "resuming <kind> pretraining of <task> at update N (<file>)", and continues to the numbers a
// run never stopped gives, at any thread count; saves only read the state, so when they happen
// changes nothing. Once the planner file is written the state file is removed. A damaged or
// foreign state file is one line `afbench: warning: ...` naming it, and training starts from
// update 0.
//
// The file (core/binary_io.h, magic "AFBPTRST", kPretrainStateVersion): cache key (u64), training
// config text, update count (i64), the trainer's SaveState (weights, optimizer step and
// moments, window order, position and generators, dropout streams), the schedule's loss sum
// (f64) and count (i64) since the last checkpoint, and the checkpoints so far (count; each its
// update, train loss, validation loss and weights).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "algos/planners/afdt_trainer.h"
#include "core/binary_io.h"
#include "core/error.h"
#include "core/stop_signals.h"
#include "core/timer.h"
#include "datasets/action_free_view.h"

namespace afb::planners {

inline constexpr uint32_t kPretrainStateVersion = 1;

// How a pretraining keeps its state.
struct PretrainStateOptions {
  bool restart = false;       // start from update 0 and replace any state file (--force)
  double save_seconds = 300;  // the longest time between saves while training
};

// <planner file>.state
std::string PretrainStatePath(const std::string& planner_path);

// Which pretraining a state file belongs to.
struct PretrainStateId {
  std::string path;          // the state file
  uint64_t key = 0;          // the planner's cache key
  std::string train_config;  // the training config's Describe()
  std::string task, kind;    // for messages
};

// Writes the state at `update` atomically: save_trainer writes the trainer's part.
void SavePretrainState(const PretrainStateId& id, int64_t update,
                       const std::function<void(BinaryWriter*)>& save_trainer,
                       const TrainProgress& progress);

enum class StateLoad {
  kNone,      // no state file: start from update 0
  kResumed,   // the trainer and *progress hold the saved state; one line said so
  kRejected,  // a damaged or foreign file: one warning line; the trainer may be half loaded
};
// Reads id.path for a pretraining of `updates` updates over a network of `param_count`
// parameters: load_trainer reads the trainer's part and returns the trainer's update count.
StateLoad LoadPretrainState(const PretrainStateId& id, int64_t updates, int64_t param_count,
                            const std::function<int64_t(BinaryReader*)>& load_trainer,
                            TrainProgress* progress);

// The update a state file was saved at; nullopt when there is none or it cannot be read. For
// status displays: it does not check whose pretraining the file holds.
std::optional<int64_t> SavedPretrainUpdate(const std::string& path);

// Removes a state file afbench wrote (no error when there is none).
void RemovePretrainState(const std::string& path);

// Trains a Trainer (AfdtTrainer, TtTrainer) of `config` on `view` to config.updates, from the
// state file when there is a usable one, saving its state as the header says; returns the
// trainer, its checkpoints in *checkpoints. A stop signal throws afb::Interrupted once the
// state is written. The caller writes the planner file, then RemovePretrainState(id.path).
template <typename Trainer, typename Config>
std::unique_ptr<Trainer> TrainKeepingState(const data::ActionFreeView& view, const Config& config,
                                           const PretrainStateId& id,
                                           const PretrainStateOptions& options,
                                           const std::function<void(int64_t, double)>& progress,
                                           std::vector<Checkpoint>* checkpoints) {
  // a fresh trainer, or the saved one
  auto trainer = std::make_unique<Trainer>(view, config);
  TrainProgress state;
  if (options.restart) {
    RemovePretrainState(id.path);
  } else {
    const StateLoad load = LoadPretrainState(
        id, config.updates, trainer->net().params().size(),
        [&](BinaryReader* r) {
          trainer->LoadState(r);
          return trainer->step();
        },
        &state);
    if (load == StateLoad::kRejected) {
      trainer = std::make_unique<Trainer>(view, config);
      state = TrainProgress{};
    }
  }

  // train; after each update: save when due or asked to stop, then stop if asked
  Stopwatch since_save;
  auto save = [&] {
    SavePretrainState(
        id, trainer->step(), [&](BinaryWriter* w) { trainer->SaveState(w); }, state);
    since_save.Restart();
  };
  auto after = [&](bool at_checkpoint) {
    if (trainer->step() >= config.updates) return true;  // the planner file comes next
    const bool stop = StopSignals::Requested();
    if (stop || at_checkpoint || since_save.Seconds() >= options.save_seconds) save();
    return !stop;
  };
  TrainWithCheckpoints(*trainer, trainer->net().params(), config.checkpoints, config.updates,
                       progress, &state, after);
  if (trainer->step() < config.updates)
    throw Interrupted(fmt::format(
        "stopped by signal {} at update {} of {}; the {} pretraining state of {} is written and "
        "the same command resumes it ({})",
        StopSignals::Signal(), trainer->step(), config.updates, id.kind, id.task, id.path));
  *checkpoints = std::move(state.checkpoints);
  return trainer;
}

}  // namespace afb::planners
