// The planner kinds, one table: AFDT ("afdt"), AF-Imitation ("imi": AFDT without return-to-go
// tokens) and AFTT ("tt"). Each kind registers its training config for a task, its pretraining
// into the cache, its part of the planner file (planner_file.h) and the making of a planner from
// that file. The planner file's save and load, the cache lookup, `afbench pretrain` and the
// online loop go through the table; nothing else tells the kinds apart.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "algos/planners/planner_cache.h"
#include "algos/planners/planner_file.h"
#include "core/binary_io.h"

namespace afb::planners {

// What a caller chooses of a pretraining; everything else is the kind's default for the task.
struct PretrainRequest {
  int64_t updates = 0;  // 0: the kind's default (the paper's 50k)
  uint64_t seed = 0;
  int threads = 1;  // results do not depend on it
  // The training state kept while training and resumed from (pretrain_state.h); not part of
  // the key.
  PretrainStateOptions state;
};

using PretrainProgress = std::function<void(int64_t update, double loss)>;

struct PlannerKind {
  std::string name;  // afdt | imi | tt
  std::string loss;  // what its checkpoints' losses are: "L1" (AFDT, AF-Imitation), "CE" (AFTT)
  // Describe() of the training config a request gives on a dataset of state_dim: with the
  // dataset's content hash, it keys the cache (PlannerKey).
  std::function<std::string(const TaskSpec&, int state_dim, const PretrainRequest&)> train_config;
  // Trains on `view` (resuming a stopped pretraining of the same key from its state file),
  // writes the cache file (its path to *path), returns the checkpoints. A stop signal ends it
  // with afb::Interrupted once the state is written.
  std::function<std::vector<Checkpoint>(const TaskSpec&, const data::ActionFreeView&,
                                        const PretrainRequest&, const PretrainProgress&,
                                        std::string* path)>
      pretrain;
  // The kind's part of a planner file (planner_file.h): write puts file.payload, the training
  // config, the dataset hash and the checkpoints; read fills them in from a file whose header
  // (kind, task) has been read, a damaged part an afb::Error naming the file.
  std::function<void(const PlannerFile&, BinaryWriter*)> write;
  std::function<void(BinaryReader*, PlannerFile*)> read;
  // A planner with the weights of checkpoint `index` of a file of this kind (MakePlanner).
  std::function<std::unique_ptr<Planner>(const PlannerFile&, int index, const PlannerLoadOptions&)>
      make;
  // The trajectories of `view` a pretraining of `seed` held out for its validation loss.
  std::function<std::vector<int64_t>(const data::ActionFreeView&, uint64_t seed)> held_out;
};

const std::vector<PlannerKind>& PlannerKinds();
// The kind named `name`; an unknown one is an afb::Error naming the choices.
const PlannerKind& FindPlannerKind(const std::string& name);

// The cache file of (task, kind, request) for the dataset `view`.
std::string CachedPlannerPath(const TaskSpec& task, const PlannerKind& kind,
                              const data::ActionFreeView& view, const PretrainRequest& request);

}  // namespace afb::planners
