#include "algos/planners/planner_cache.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdlib>

#include "algos/planners/planner_kinds.h"
#include "core/error.h"
#include "core/rng.h"

namespace afb::planners {

PretrainConfig DefaultPretrainConfig(const TaskSpec& task, bool use_rtg) {
  PretrainConfig c;
  c.model.blocks = task.planner_blocks;
  c.model.use_rtg = use_rtg;
  c.rtg_scale = task.rtg_scale;
  return c;
}

std::string PlannerCacheDir() {
  const char* cache = std::getenv("AFBENCH_CACHE");
  if (cache != nullptr && *cache != '\0') return std::string(cache) + "/planners";
  const char* home = std::getenv("HOME");
  if (home == nullptr || *home == '\0') Fail("HOME is not set; set AFBENCH_CACHE to a folder");
  return std::string(home) + "/.cache/afbench/planners";
}

uint64_t PlannerKey(uint64_t dataset_hash, const std::string& train_config) {
  return SeedFor(dataset_hash, train_config);
}

uint64_t PlannerKey(uint64_t dataset_hash, const PretrainConfig& config) {
  return PlannerKey(dataset_hash, config.Describe());
}

std::string PlannerCachePath(const std::string& task, const std::string& kind, uint64_t key) {
  return fmt::format("{}/{}-{}-{:016x}.afb", PlannerCacheDir(), task, kind, key);
}

int SelectCheckpoint(const std::vector<Checkpoint>& cks, const std::string& task,
                     const std::string& kind, int64_t update) {
  AFB_CHECK(!cks.empty(), "planner file for {} has no checkpoints", task);
  const auto finite = [](const Checkpoint& c) {
    return std::isfinite(c.valid_loss) && std::isfinite(c.train_loss);
  };
  if (update > 0) {
    std::string have;
    for (size_t i = 0; i < cks.size(); ++i) {
      if (cks[i].update == update) {
        if (!finite(cks[i]))
          Fail(
              "planner {}-{}: the checkpoint at {} updates has a non-finite loss (validation {}, "
              "training {}) (--planner-checkpoint)",
              task, kind, update, cks[i].valid_loss, cks[i].train_loss);
        return int(i);
      }
      have += fmt::format("{}{}", have.empty() ? "" : ", ", cks[i].update);
    }
    Fail("planner {}-{} has no checkpoint at {} updates (have: {})", task, kind, update, have);
  }
  // the lowest finite validation loss; a non-finite checkpoint is never chosen
  int best = -1;
  for (size_t i = 0; i < cks.size(); ++i)
    if (finite(cks[i]) && (best < 0 || cks[i].valid_loss < cks[best].valid_loss)) best = int(i);
  if (best < 0) Fail("planner {}-{}: every checkpoint has a non-finite loss", task, kind);
  return best;
}

int SelectCheckpoint(const PlannerFile& f, int64_t update) {
  return SelectCheckpoint(f.checkpoints, f.task, f.kind, update);
}

std::unique_ptr<Planner> MakePlanner(const PlannerFile& f, int index,
                                     const PlannerLoadOptions& options) {
  AFB_CHECK(index >= 0 && index < int(f.checkpoints.size()), "checkpoint index {} of {}", index,
            f.checkpoints.size());
  return FindPlannerKind(f.kind).make(f, index, options);
}

PlannerFile PretrainToCache(const TaskSpec& task, const std::string& kind,
                            const data::ActionFreeView& view, PretrainConfig config,
                            const std::function<void(int64_t, double)>& progress, std::string* path,
                            const PretrainStateOptions& state) {
  config.model.state_dim = view.obs_dim();
  const uint64_t key = PlannerKey(view.content_hash(), config);
  const std::string out = PlannerCachePath(task.name, kind, key);
  const PretrainStateId id{PretrainStatePath(out), key, config.Describe(), task.name, kind};
  PlannerFile f;
  const auto trainer =
      TrainKeepingState<AfdtTrainer>(view, config, id, state, progress, &f.checkpoints);
  f.task = task.name;
  f.kind = kind;
  f.train_config = config.Describe();
  f.dataset_hash = view.content_hash();
  AfdtPayload p;
  p.model = trainer->config().model;
  p.stats.state_mean.assign(view.state_mean().begin(), view.state_mean().end());
  p.stats.state_std.assign(view.state_std().begin(), view.state_std().end());
  p.stats.delta_mean.assign(view.delta_mean().begin(), view.delta_mean().end());
  p.stats.delta_std.assign(view.delta_std().begin(), view.delta_std().end());
  p.stats.rtg_target = task.rtg_target;
  p.stats.rtg_scale = task.rtg_scale;
  f.payload = std::move(p);
  SavePlannerFile(out, f);
  RemovePretrainState(id.path);
  if (path) *path = out;
  return f;
}

// --- AFTT ----------------------------------------------------------------------------------------

TtPretrainConfig DefaultTtPretrainConfig(const TaskSpec& /*task*/) { return TtPretrainConfig{}; }

uint64_t TtPlannerKey(uint64_t dataset_hash, const TtPretrainConfig& config) {
  return PlannerKey(dataset_hash, config.Describe());
}

PlannerFile TtPretrainToCache(const TaskSpec& task, const data::ActionFreeView& view,
                              TtPretrainConfig config,
                              const std::function<void(int64_t, double)>& progress,
                              std::string* path, const PretrainStateOptions& state) {
  config.model.state_dim = view.obs_dim();
  const uint64_t key = TtPlannerKey(view.content_hash(), config);
  const std::string out = PlannerCachePath(task.name, "tt", key);
  const PretrainStateId id{PretrainStatePath(out), key, config.Describe(), task.name, "tt"};
  PlannerFile f;
  const auto trainer =
      TrainKeepingState<TtTrainer>(view, config, id, state, progress, &f.checkpoints);
  f.task = task.name;
  f.kind = "tt";
  f.train_config = config.Describe();
  f.dataset_hash = view.content_hash();
  TtPayload p;
  p.model = trainer->config().model;
  p.disc = trainer->discretizer();
  p.state_std.assign(view.state_std().begin(), view.state_std().end());
  f.payload = std::move(p);
  SavePlannerFile(out, f);
  RemovePretrainState(id.path);
  if (path) *path = out;
  return f;
}

}  // namespace afb::planners
