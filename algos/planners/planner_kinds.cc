#include "algos/planners/planner_kinds.h"

#include <fmt/format.h>

#include <fstream>

#include "core/atomic_file.h"
#include "core/binary_io.h"
#include "core/error.h"
#include "datasets/cache.h"
#include "envs/env_spec.h"

namespace afb::planners {
namespace {

// --- AFDT and AF-Imitation: one trainer and file format, told apart by use_rtg ---

PretrainConfig AfdtConfigFor(const TaskSpec& task, const std::string& kind, int state_dim,
                             const PretrainRequest& r) {
  PretrainConfig c = DefaultPretrainConfig(task, kind);
  if (r.updates > 0) c.updates = r.updates;
  c.seed = r.seed;
  c.threads = r.threads;
  c.model.state_dim = state_dim;
  return c;
}

PlannerKind AfdtKind(const std::string& kind) {
  PlannerKind k;
  k.name = kind;
  k.loss = "L1";
  k.train_config = [kind](const TaskSpec& task, int state_dim, const PretrainRequest& r) {
    return AfdtConfigFor(task, kind, state_dim, r).Describe();
  };
  k.pretrain = [kind](const TaskSpec& task, const data::ActionFreeView& view,
                      const PretrainRequest& r, const PretrainProgress& progress,
                      std::string* path) {
    return PretrainToCache(task, kind, view, AfdtConfigFor(task, kind, view.obs_dim(), r), progress,
                           path)
        .checkpoints;
  };
  k.checkpoints = [](const std::string& path) { return LoadPlannerFile(path).checkpoints; };
  k.load = [](const TaskSpec&, const std::string& path, const PlannerLoadOptions& o,
              int64_t* update) -> std::unique_ptr<Planner> {
    const PlannerFile f = LoadPlannerFile(path);
    const int index = SelectCheckpoint(f, o.checkpoint);
    *update = f.checkpoints[index].update;
    return MakePlanner(f, index, o.planner);
  };
  return k;
}

// --- AFTT ---

TtPretrainConfig TtConfigFor(const TaskSpec& task, int state_dim, const PretrainRequest& r) {
  TtPretrainConfig c = DefaultTtPretrainConfig(task);
  if (r.updates > 0) c.updates = r.updates;
  c.seed = r.seed;
  c.threads = r.threads;
  c.model.state_dim = state_dim;
  return c;
}

PlannerKind TtKind() {
  PlannerKind k;
  k.name = "tt";
  k.loss = "CE";
  k.train_config = [](const TaskSpec& task, int state_dim, const PretrainRequest& r) {
    return TtConfigFor(task, state_dim, r).Describe();
  };
  k.pretrain = [](const TaskSpec& task, const data::ActionFreeView& view, const PretrainRequest& r,
                  const PretrainProgress& progress, std::string* path) {
    return TtPretrainToCache(task, view, TtConfigFor(task, view.obs_dim(), r), progress, path)
        .checkpoints;
  };
  k.checkpoints = [](const std::string& path) { return LoadTtPlannerFile(path).checkpoints; };
  k.load = [](const TaskSpec& task, const std::string& path, const PlannerLoadOptions& options,
              int64_t* update) -> std::unique_ptr<Planner> {
    const TtPlannerFile f = LoadTtPlannerFile(path);
    TtPlannerOptions o = options.tt;
    o.threads = options.planner.threads;
    // The search must fit the model's window (TtPlanner checks it too; this names the flags).
    o.search.CheckFits(f.model.context_len, fmt::format("the {} tt planner's model", task.name));
    const int index = SelectCheckpoint(f, options.checkpoint);
    *update = f.checkpoints[index].update;
    return MakeTtPlanner(f, index, o);
  };
  return k;
}

}  // namespace

const std::vector<PlannerKind>& PlannerKinds() {
  static const std::vector<PlannerKind> kinds = {AfdtKind("afdt"), AfdtKind("imi"), TtKind()};
  return kinds;
}

const PlannerKind& FindPlannerKind(const std::string& name) {
  for (const PlannerKind& k : PlannerKinds())
    if (k.name == name) return k;
  Fail("unknown planner '{}' (choose afdt, imi or tt)", name);
}

std::string CachedPlannerPath(const TaskSpec& task, const PlannerKind& kind,
                              const data::ActionFreeView& view, const PretrainRequest& request) {
  const uint64_t key =
      PlannerKey(view.content_hash(), kind.train_config(task, view.obs_dim(), request));
  return PlannerCachePath(task.name, kind.name, key);
}

std::unique_ptr<Planner> LoadCachedPlanner(const TaskSpec& task, const std::string& kind_name,
                                           const PlannerLoadOptions& options,
                                           PlannerProvenance* provenance) {
  const PlannerKind& kind = FindPlannerKind(kind_name);
  const std::string data_path = data::FindDatasetFile(task.name, task.d4rl_file);
  const data::ActionFreeView view =
      data::ReadActionFreeView(data_path, envs::MakeEnvSpec(task.env).obs_dim);
  const PretrainRequest request{.updates = options.updates, .seed = options.seed};
  const std::string train_config = kind.train_config(task, view.obs_dim(), request);
  const uint64_t key = PlannerKey(view.content_hash(), train_config);
  const std::string path = PlannerCachePath(task.name, kind.name, key);
  std::string extra;
  if (options.updates > 0) extra += fmt::format(" --updates {}", options.updates);
  if (options.seed != 0) extra += fmt::format(" --seed {}", options.seed);
  if (!std::ifstream(path).good())
    Fail(
        "no pretrained {} planner for {} in the cache ({}); `afbench pretrain --task {} "
        "--planner {}{}` makes it",
        kind.name, task.name, path, task.name, kind.name, extra);
  if (provenance != nullptr) {
    const std::string bytes = ReadFile(path);
    provenance->dataset_path = data_path;
    provenance->dataset_hash = view.content_hash();
    provenance->planner_key = key;
    provenance->planner_file_hash = Checksum64(bytes.data(), bytes.size());
  }
  int64_t update = 0;
  std::unique_ptr<Planner> planner = kind.load(task, path, options, &update);
  if (provenance != nullptr) provenance->checkpoint_update = update;
  return planner;
}

}  // namespace afb::planners
