// The planner cache: pretrained AFDT / AF-Imitation / AFTT planners on disk, and the factory the
// online loop uses.
//
// A planner file ($AFBENCH_CACHE/planners/<task>-<planner>-<key>.afb, default cache
// ~/.cache/afbench) holds the architecture, the training config, the dataset hash, the
// normalisation statistics, the task's RTG target/scale and every checkpoint (update count,
// train and validation loss, weights). key = hash(dataset content hash, training config), so a
// new dataset or a changed config never reuses a stale planner. Written atomically with magic,
// version and checksum (afb::SaveBinaryFile). AFTT files ("tt") have their own magic and layout
// (model, discretiser, state std, checkpoints), so AFDT / AF-Imitation files are unchanged.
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
#include "datasets/tasks.h"

namespace afb::planners {

inline constexpr char kPlannerFileMagic[] = "AFBPLANR";
inline constexpr uint32_t kPlannerFileVersion = 1;

struct PlannerFile {
  std::string task;  // "maze2d-medium"
  std::string kind;  // "afdt" | "imi"
  AfdtConfig model;
  std::string train_config;   // PretrainConfig::Describe()
  uint64_t dataset_hash = 0;  // ActionFreeView::content_hash()
  PlannerStats stats;
  std::vector<Checkpoint> checkpoints;
};

// "afdt" | "imi" -> use_rtg; anything else ("tt" included: it has no RTG switch) is an
// afb::Error naming the choices.
bool PlannerUsesRtg(const std::string& kind);

// The paper's pretraining setup for a task: 128 wide, task.planner_blocks blocks, K 20,
// the task's rtg_scale; AF-Imitation without RTG tokens.
PretrainConfig DefaultPretrainConfig(const TaskSpec& task, const std::string& kind);

// $AFBENCH_CACHE/planners (default ~/.cache/afbench/planners).
std::string PlannerCacheDir();
// hash(dataset hash, training config text): the cache key of every planner kind.
uint64_t PlannerKey(uint64_t dataset_hash, const std::string& train_config);
// PlannerKey(dataset hash, config.Describe()).
uint64_t PlannerKey(uint64_t dataset_hash, const PretrainConfig& config);
// <cache>/planners/<task>-<kind>-<key as 16 hex digits>.afb
std::string PlannerCachePath(const std::string& task, const std::string& kind, uint64_t key);

void SavePlannerFile(const std::string& path, const PlannerFile& file);
PlannerFile LoadPlannerFile(const std::string& path);

// Index of the checkpoint to use: `update` > 0 selects that update count (an error lists the
// ones present, or names a non-finite loss); 0 selects the lowest finite validation loss. task and
// kind name the planner in errors.
int SelectCheckpoint(const std::vector<Checkpoint>& checkpoints, const std::string& task,
                     const std::string& kind, int64_t update = 0);
int SelectCheckpoint(const PlannerFile& file, int64_t update = 0);

// A planner with the weights of checkpoint `index`.
std::unique_ptr<AfdtPlanner> MakePlanner(const PlannerFile& file, int index,
                                         const AfdtPlannerOptions& options = {});

// Trains a planner for (task, kind) on `view` with `config` (state_dim taken from the view) and
// writes it to PlannerCachePath(task, kind, PlannerKey(view hash, config)); returns the file.
// progress(update, loss) after every update.
PlannerFile PretrainToCache(const TaskSpec& task, const std::string& kind,
                            const data::ActionFreeView& view, PretrainConfig config,
                            const std::function<void(int64_t, double)>& progress = {},
                            std::string* path = nullptr);

// ---------------------------------------------------------------------------------------------
// AFTT ("tt") planner files.
inline constexpr char kTtPlannerFileMagic[] = "AFBTTPLN";
inline constexpr uint32_t kTtPlannerFileVersion = 1;

struct TtPlannerFile {
  std::string task;
  TtConfig model;
  std::string train_config;   // TtPretrainConfig::Describe()
  uint64_t dataset_hash = 0;  // ActionFreeView::content_hash()
  Discretizer disc;           // (state_dim + 2) dims
  std::vector<float> state_std;
  std::vector<Checkpoint> checkpoints;
};

// Faster-TT's model (4 layers x 4 heads x 128, 100 bins, 10 transitions) and schedule (AdamW
// 6e-4, warmup + cosine) at afbench's CPU batch and length (aftt_trainer.h).
TtPretrainConfig DefaultTtPretrainConfig(const TaskSpec& task);
uint64_t TtPlannerKey(uint64_t dataset_hash, const TtPretrainConfig& config);
void SaveTtPlannerFile(const std::string& path, const TtPlannerFile& file);
TtPlannerFile LoadTtPlannerFile(const std::string& path);
int SelectCheckpoint(const TtPlannerFile& file, int64_t update = 0);
std::unique_ptr<TtPlanner> MakeTtPlanner(const TtPlannerFile& file, int index,
                                         const TtPlannerOptions& options = {});
// Trains an AFTT planner on `view` and writes it to PlannerCachePath(task, "tt", key).
TtPlannerFile TtPretrainToCache(const TaskSpec& task, const data::ActionFreeView& view,
                                TtPretrainConfig config,
                                const std::function<void(int64_t, double)>& progress = {},
                                std::string* path = nullptr);

struct PlannerLoadOptions {
  int64_t updates = 0;     // training length the planner was made with (0: the default 50k)
  uint64_t seed = 0;       // pretraining seed
  int64_t checkpoint = 0;  // SelectCheckpoint's `update` (0: lowest validation loss)
  AfdtPlannerOptions planner;
  // "tt": beam search settings; its threads are planner.threads, its sampling seed tt.seed.
  TtPlannerOptions tt;
};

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

}  // namespace afb::planners
