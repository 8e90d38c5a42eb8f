// The planner kinds, one table: AFDT ("afdt"), AF-Imitation ("imi": AFDT without return-to-go
// tokens) and AFTT ("tt"). Each kind registers its training config for a task, its pretraining
// into the cache, the reading of its cache file and the making of a planner from that file.
// The cache lookup, `afbench pretrain` and the online loop go through the table; nothing else
// tells the kinds apart.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "algos/planners/planner_cache.h"

namespace afb::planners {

// What a caller chooses of a pretraining; everything else is the kind's default for the task.
struct PretrainRequest {
  int64_t updates = 0;  // 0: the kind's default (the paper's 50k)
  uint64_t seed = 0;
  int threads = 1;  // results do not depend on it
};

using PretrainProgress = std::function<void(int64_t update, double loss)>;

struct PlannerKind {
  std::string name;  // afdt | imi | tt
  std::string loss;  // what its checkpoints' losses are: "L1" (AFDT, AF-Imitation), "CE" (AFTT)
  // Describe() of the training config a request gives on a dataset of state_dim: with the
  // dataset's content hash, it keys the cache (PlannerKey).
  std::function<std::string(const TaskSpec&, int state_dim, const PretrainRequest&)> train_config;
  // Trains on `view`, writes the cache file (its path to *path), returns the checkpoints.
  std::function<std::vector<Checkpoint>(const TaskSpec&, const data::ActionFreeView&,
                                        const PretrainRequest&, const PretrainProgress&,
                                        std::string* path)>
      pretrain;
  // The checkpoints of a cache file (read whole, so a damaged file is an error).
  std::function<std::vector<Checkpoint>(const std::string& path)> checkpoints;
  // A planner from a cache file: checkpoint options.checkpoint (0: lowest validation loss),
  // whose update count goes to *update.
  std::function<std::unique_ptr<Planner>(const TaskSpec&, const std::string& path,
                                         const PlannerLoadOptions&, int64_t* update)>
      load;
};

const std::vector<PlannerKind>& PlannerKinds();
// The kind named `name`; an unknown one is an afb::Error naming the choices.
const PlannerKind& FindPlannerKind(const std::string& name);

// The cache file of (task, kind, request) for the dataset `view`.
std::string CachedPlannerPath(const TaskSpec& task, const PlannerKind& kind,
                              const data::ActionFreeView& view, const PretrainRequest& request);

}  // namespace afb::planners
