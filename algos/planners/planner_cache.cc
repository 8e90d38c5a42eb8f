#include "algos/planners/planner_cache.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>

#include "algos/nn/serialize.h"
#include "core/atomic_file.h"
#include "core/binary_io.h"
#include "core/error.h"
#include "core/rng.h"
#include "datasets/cache.h"
#include "envs/env_spec.h"

namespace afb::planners {

bool PlannerUsesRtg(const std::string& kind) {
  if (kind == "afdt") return true;
  if (kind == "imi") return false;
  if (kind == "tt")
    Fail("planner 'tt' (AFTT) has its own trainer: DefaultTtPretrainConfig / TtPretrainToCache");
  Fail("unknown planner '{}' (choose afdt, imi or tt)", kind);
}

PretrainConfig DefaultPretrainConfig(const TaskSpec& task, const std::string& kind) {
  PretrainConfig c;
  c.model.blocks = task.planner_blocks;
  c.model.use_rtg = PlannerUsesRtg(kind);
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

namespace {

void PutConfig(const AfdtConfig& c, BinaryWriter* w) {
  for (int v : {c.state_dim, c.hidden, c.blocks, c.heads, c.context_len, c.max_timestep})
    w->Put<int32_t>(v);
  w->Put<double>(c.dropout);
  w->Put<uint8_t>(c.use_rtg);
}

AfdtConfig GetConfig(BinaryReader* r) {
  AfdtConfig c;
  for (int* v : {&c.state_dim, &c.hidden, &c.blocks, &c.heads, &c.context_len, &c.max_timestep})
    *v = r->Get<int32_t>();
  c.dropout = r->Get<double>();
  c.use_rtg = r->Get<uint8_t>() != 0;
  try {
    c.Validate();
  } catch (const Error& e) {
    Fail("{}: corrupt planner file: {}", r->what(), e.what());
  }
  return c;
}

// The checkpoint list both planner files end with: count, then per checkpoint the update,
// train and validation loss and the weights in `params`' layout (any net's ParamStore).
template <typename Params>
void PutCheckpoints(const std::vector<Checkpoint>& cks, Params& params, const char* what,
                    BinaryWriter* w) {
  w->Put<uint64_t>(cks.size());
  for (const Checkpoint& c : cks) {
    AFB_CHECK_EQ(int64_t(c.params.size()), params.size(),
                 "{}: checkpoint {} has the wrong parameter count", what, c.update);
    w->Put<int64_t>(c.update);
    w->Put<double>(c.train_loss);
    w->Put<double>(c.valid_loss);
    std::copy(c.params.begin(), c.params.end(), params.params());
    nn::WriteParams(params, w);
  }
}

template <typename Params>
std::vector<Checkpoint> GetCheckpoints(Params& params, const std::string& path, BinaryReader* r) {
  const uint64_t n = r->Get<uint64_t>();
  if (n == 0 || n > 1000) Fail("{}: corrupt planner file: {} checkpoints", path, n);
  std::vector<Checkpoint> cks;
  for (uint64_t i = 0; i < n; ++i) {
    Checkpoint c;
    c.update = r->Get<int64_t>();
    c.train_loss = r->Get<double>();
    c.valid_loss = r->Get<double>();
    nn::ReadParams(r, &params);
    c.params.assign(params.params(), params.params() + params.size());
    cks.push_back(std::move(c));
  }
  return cks;
}

}  // namespace

void SavePlannerFile(const std::string& path, const PlannerFile& f) {
  BinaryWriter w;
  w.PutString(f.task);
  w.PutString(f.kind);
  PutConfig(f.model, &w);
  w.PutString(f.train_config);
  w.Put<uint64_t>(f.dataset_hash);
  for (const auto* v :
       {&f.stats.state_mean, &f.stats.state_std, &f.stats.delta_mean, &f.stats.delta_std})
    w.PutVector(*v);
  w.Put<double>(f.stats.rtg_target);
  w.Put<double>(f.stats.rtg_scale);
  AfdtNet<float> net(f.model);  // layout for the weights
  PutCheckpoints(f.checkpoints, net.params(), "SavePlannerFile", &w);
  SaveBinaryFile(path, kPlannerFileMagic, kPlannerFileVersion, w.bytes());
}

PlannerFile LoadPlannerFile(const std::string& path) {
  const std::string payload =
      LoadBinaryFile(path, kPlannerFileMagic, kPlannerFileVersion, "planner");
  BinaryReader r(payload, path);
  PlannerFile f;
  f.task = r.GetString();
  f.kind = r.GetString();
  f.model = GetConfig(&r);
  f.train_config = r.GetString();
  f.dataset_hash = r.Get<uint64_t>();
  const uint64_t D = f.model.state_dim;
  for (auto* v :
       {&f.stats.state_mean, &f.stats.state_std, &f.stats.delta_mean, &f.stats.delta_std}) {
    r.GetVector(v, D);
    if (v->size() != D)
      Fail("{}: corrupt planner file: statistics of size {}, not {}", path, v->size(), D);
  }
  f.stats.rtg_target = r.Get<double>();
  f.stats.rtg_scale = r.Get<double>();
  AfdtNet<float> net(f.model);
  f.checkpoints = GetCheckpoints(net.params(), path, &r);
  return f;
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
int SelectCheckpoint(const TtPlannerFile& f, int64_t update) {
  return SelectCheckpoint(f.checkpoints, f.task, "tt", update);
}

std::unique_ptr<AfdtPlanner> MakePlanner(const PlannerFile& f, int index,
                                         const AfdtPlannerOptions& options) {
  AFB_CHECK(index >= 0 && index < int(f.checkpoints.size()), "checkpoint index {} of {}", index,
            f.checkpoints.size());
  auto net = std::make_shared<AfdtNet<float>>(f.model);
  const std::vector<float>& p = f.checkpoints[index].params;
  AFB_CHECK_EQ(int64_t(p.size()), net->params().size(), "checkpoint parameter count");
  std::copy(p.begin(), p.end(), net->params().params());
  return std::make_unique<AfdtPlanner>(std::move(net), f.stats, options);
}

PlannerFile PretrainToCache(const TaskSpec& task, const std::string& kind,
                            const data::ActionFreeView& view, PretrainConfig config,
                            const std::function<void(int64_t, double)>& progress,
                            std::string* path) {
  AFB_CHECK_EQ(config.model.use_rtg, PlannerUsesRtg(kind), "PretrainToCache: config vs planner");
  config.model.state_dim = view.obs_dim();
  AfdtTrainer trainer(view, config);
  PlannerFile f;
  f.checkpoints = trainer.Train(progress);
  f.task = task.name;
  f.kind = kind;
  f.model = trainer.config().model;
  f.train_config = config.Describe();
  f.dataset_hash = view.content_hash();
  f.stats.state_mean.assign(view.state_mean().begin(), view.state_mean().end());
  f.stats.state_std.assign(view.state_std().begin(), view.state_std().end());
  f.stats.delta_mean.assign(view.delta_mean().begin(), view.delta_mean().end());
  f.stats.delta_std.assign(view.delta_std().begin(), view.delta_std().end());
  f.stats.rtg_target = task.rtg_target;
  f.stats.rtg_scale = task.rtg_scale;
  const std::string out =
      PlannerCachePath(task.name, kind, PlannerKey(view.content_hash(), config));
  SavePlannerFile(out, f);
  if (path) *path = out;
  return f;
}

// --- AFTT ----------------------------------------------------------------------------------------

TtPretrainConfig DefaultTtPretrainConfig(const TaskSpec& /*task*/) { return TtPretrainConfig{}; }

uint64_t TtPlannerKey(uint64_t dataset_hash, const TtPretrainConfig& config) {
  return PlannerKey(dataset_hash, config.Describe());
}

namespace {

void PutTtConfig(const TtConfig& c, BinaryWriter* w) {
  for (int v : {c.state_dim, c.bins, c.hidden, c.layers, c.heads, c.context_len})
    w->Put<int32_t>(v);
  w->Put<double>(c.dropout);
}

TtConfig GetTtConfig(BinaryReader* r) {
  TtConfig c;
  for (int* v : {&c.state_dim, &c.bins, &c.hidden, &c.layers, &c.heads, &c.context_len})
    *v = r->Get<int32_t>();
  c.dropout = r->Get<double>();
  try {
    c.Validate();
  } catch (const Error& e) {
    Fail("{}: corrupt planner file: {}", r->what(), e.what());
  }
  return c;
}

}  // namespace

void SaveTtPlannerFile(const std::string& path, const TtPlannerFile& f) {
  BinaryWriter w;
  w.PutString(f.task);
  PutTtConfig(f.model, &w);
  w.PutString(f.train_config);
  w.Put<uint64_t>(f.dataset_hash);
  w.PutVector(f.disc.lo());
  w.PutVector(f.disc.hi());
  w.PutVector(f.state_std);
  TtNet<float> net(f.model);  // layout for the weights
  PutCheckpoints(f.checkpoints, net.params(), "SaveTtPlannerFile", &w);
  SaveBinaryFile(path, kTtPlannerFileMagic, kTtPlannerFileVersion, w.bytes());
}

TtPlannerFile LoadTtPlannerFile(const std::string& path) {
  const std::string payload =
      LoadBinaryFile(path, kTtPlannerFileMagic, kTtPlannerFileVersion, "AFTT planner");
  BinaryReader r(payload, path);
  TtPlannerFile f;
  f.task = r.GetString();
  f.model = GetTtConfig(&r);
  f.train_config = r.GetString();
  f.dataset_hash = r.Get<uint64_t>();
  const uint64_t M = f.model.transition_dim(), D = f.model.state_dim;
  std::vector<float> lo, hi;
  r.GetVector(&lo, M);
  r.GetVector(&hi, M);
  r.GetVector(&f.state_std, D);
  if (lo.size() != M || hi.size() != M || f.state_std.size() != D)
    Fail("{}: corrupt planner file: bins for {} / {} dims and std for {}, expected {} and {}", path,
         lo.size(), hi.size(), f.state_std.size(), M, D);
  try {
    f.disc = Discretizer(std::move(lo), std::move(hi), f.model.bins);
  } catch (const Error& e) {
    Fail("{}: corrupt planner file: {}", path, e.what());
  }
  TtNet<float> net(f.model);
  f.checkpoints = GetCheckpoints(net.params(), path, &r);
  return f;
}

std::unique_ptr<TtPlanner> MakeTtPlanner(const TtPlannerFile& f, int index,
                                         const TtPlannerOptions& options) {
  AFB_CHECK(index >= 0 && index < int(f.checkpoints.size()), "checkpoint index {} of {}", index,
            f.checkpoints.size());
  auto net = std::make_shared<TtNet<float>>(f.model);
  const std::vector<float>& p = f.checkpoints[index].params;
  AFB_CHECK_EQ(int64_t(p.size()), net->params().size(), "checkpoint parameter count");
  std::copy(p.begin(), p.end(), net->params().params());
  return std::make_unique<TtPlanner>(std::move(net), f.disc, f.state_std, options);
}

TtPlannerFile TtPretrainToCache(const TaskSpec& task, const data::ActionFreeView& view,
                                TtPretrainConfig config,
                                const std::function<void(int64_t, double)>& progress,
                                std::string* path) {
  config.model.state_dim = view.obs_dim();
  TtTrainer trainer(view, config);
  TtPlannerFile f;
  f.checkpoints = trainer.Train(progress);
  f.task = task.name;
  f.model = trainer.config().model;
  f.train_config = config.Describe();
  f.dataset_hash = view.content_hash();
  f.disc = trainer.discretizer();
  f.state_std.assign(view.state_std().begin(), view.state_std().end());
  const std::string out =
      PlannerCachePath(task.name, "tt", TtPlannerKey(view.content_hash(), config));
  SaveTtPlannerFile(out, f);
  if (path) *path = out;
  return f;
}

}  // namespace afb::planners
