// The planner cache: pretrained AFDT / AF-Imitation / AFTT planners on disk, and the factory the
// online loop uses.
//
// A planner file ($AFBENCH_CACHE/planners/<task>-<planner>-<key>.afb, default cache
// ~/.cache/afbench) holds the architecture, the training config, the dataset hash, what planning
// needs besides the weights (AFDT: normalisation statistics, RTG target/scale; AFTT: the token
// bins, the state std) and every checkpoint (update count, train and validation loss, weights),
// in the one planner file format of every kind (planner_file.h). key = hash(dataset content
// hash, training config), so a new dataset or a changed config never reuses a stale planner.
// While a pretraining runs, <planner file>.state holds its training state, from which a stopped
// pretraining resumes (pretrain_state.h).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "algos/planners/afdt_planner.h"
#include "algos/planners/afdt_trainer.h"
#include "algos/planners/aftt_planner.h"
#include "algos/planners/aftt_trainer.h"
#include "algos/planners/planner_file.h"
#include "algos/planners/pretrain_state.h"
#include "datasets/action_free_view.h"
#include "datasets/tasks.h"

namespace afb::planners {

// The paper's AFDT pretraining setup for a task: 128 wide, task.planner_blocks blocks, K 20,
// the task's rtg_scale; with RTG tokens (AFDT) or without (AF-Imitation).
PretrainConfig DefaultPretrainConfig(const TaskSpec& task, bool use_rtg);

// $AFBENCH_CACHE/planners (default ~/.cache/afbench/planners).
std::string PlannerCacheDir();
// hash(dataset hash, training config text): the cache key of every planner kind.
uint64_t PlannerKey(uint64_t dataset_hash, const std::string& train_config);
// PlannerKey(dataset hash, config.Describe()).
uint64_t PlannerKey(uint64_t dataset_hash, const PretrainConfig& config);
// <cache>/planners/<task>-<kind>-<key as 16 hex digits>.afb
std::string PlannerCachePath(const std::string& task, const std::string& kind, uint64_t key);

// Index of the checkpoint to use: `update` > 0 selects that update count (an error lists the
// ones present, or names a non-finite loss); 0 selects the lowest finite validation loss. task and
// kind name the planner in errors.
int SelectCheckpoint(const std::vector<Checkpoint>& checkpoints, const std::string& task,
                     const std::string& kind, int64_t update = 0);
int SelectCheckpoint(const PlannerFile& file, int64_t update = 0);

// Trains an AFDT planner for (task, kind: afdt | imi, as config.model.use_rtg) on `view` with
// `config` (state_dim taken from the view) and writes it to PlannerCachePath(task, kind,
// PlannerKey(view hash, config)); returns the file. The training state is kept beside it and a
// stopped pretraining resumes (pretrain_state.h; a stop signal is afb::Interrupted).
// progress(update, loss) after every update.
PlannerFile PretrainToCache(const TaskSpec& task, const std::string& kind,
                            const data::ActionFreeView& view, PretrainConfig config,
                            const std::function<void(int64_t, double)>& progress = {},
                            std::string* path = nullptr, const PretrainStateOptions& state = {});

// Faster-TT's model (4 layers x 4 heads x 128, 100 bins, 10 transitions) and schedule (AdamW
// 6e-4, warmup + cosine) at afbench's CPU batch and length (aftt_trainer.h).
TtPretrainConfig DefaultTtPretrainConfig(const TaskSpec& task);
uint64_t TtPlannerKey(uint64_t dataset_hash, const TtPretrainConfig& config);
// Trains an AFTT planner on `view` and writes it to PlannerCachePath(task, "tt", key), keeping
// and resuming its training state as PretrainToCache does.
PlannerFile TtPretrainToCache(const TaskSpec& task, const data::ActionFreeView& view,
                              TtPretrainConfig config,
                              const std::function<void(int64_t, double)>& progress = {},
                              std::string* path = nullptr, const PretrainStateOptions& state = {});

struct PlannerLoadOptions {
  int64_t updates = 0;     // training length the planner was made with (0: the default 50k)
  uint64_t seed = 0;       // pretraining seed
  int64_t checkpoint = 0;  // SelectCheckpoint's `update` (0: lowest validation loss)
  AfdtPlannerOptions planner;
  // "tt": beam search settings; its threads are planner.threads, its sampling seed tt.seed.
  TtPlannerOptions tt;
};

// A planner with the weights of checkpoint `index` of `file`, made by the file's kind (an AFTT
// search that does not fit the model's window is an afb::Error naming the flags).
std::unique_ptr<Planner> MakePlanner(const PlannerFile& file, int index,
                                     const PlannerLoadOptions& options = {});

// Where a loaded planner came from: what a run records in its config.json so that each result
// can be traced to its data and a resume can tell when either changed.
struct PlannerProvenance {
  std::string dataset_path;
  uint64_t dataset_hash = 0;       // ActionFreeView::content_hash() of that file
  uint64_t planner_key = 0;        // the cache key: hash(dataset hash, training config)
  uint64_t planner_file_hash = 0;  // Checksum64 of the planner file's bytes
  int64_t checkpoint_update = 0;   // update count of the checkpoint loaded
};

// The factory the online loop calls (kind "afdt", "imi" or "tt", planner_kinds.h): finds the
// task's dataset, computes the cache key and loads the cached planner. Throws afb::Error saying
// `afbench pretrain --task T --planner P` makes it when it is not there. `provenance`, when
// given, is filled in.
std::unique_ptr<Planner> LoadCachedPlanner(const TaskSpec& task, const std::string& kind,
                                           const PlannerLoadOptions& options = {},
                                           PlannerProvenance* provenance = nullptr);
// The same for a planner trained on `view`, read from `data_path`, which need not be the task's
// file: `dataset_flag` true puts `--dataset <data_path>` into the pretrain command the error
// names.
std::unique_ptr<Planner> LoadCachedPlanner(const TaskSpec& task, const std::string& kind,
                                           const data::ActionFreeView& view,
                                           const std::string& data_path, bool dataset_flag,
                                           const PlannerLoadOptions& options,
                                           PlannerProvenance* provenance = nullptr);

}  // namespace afb::planners
