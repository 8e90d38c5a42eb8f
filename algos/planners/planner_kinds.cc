#include "algos/planners/planner_kinds.h"

#include <fmt/format.h>

#include <fstream>

#include "algos/nn/serialize.h"
#include "core/atomic_file.h"
#include "core/binary_io.h"
#include "core/error.h"
#include "datasets/cache.h"
#include "envs/env_spec.h"

namespace afb::planners {
namespace {

// --- what the kinds' parts of a planner file share ---

// The training config and dataset hash.
void PutProvenance(const PlannerFile& f, BinaryWriter* w) {
  w->PutString(f.train_config);
  w->Put<uint64_t>(f.dataset_hash);
}

void GetProvenance(BinaryReader* r, PlannerFile* f) {
  f->train_config = r->GetString();
  f->dataset_hash = r->Get<uint64_t>();
}

// The checkpoint list a kind's part ends with: count, then per checkpoint the update, train and
// validation loss and the weights in `params`' layout (the kind's network's ParamStore).
template <typename Params>
void PutCheckpoints(const std::vector<Checkpoint>& cks, Params& params, BinaryWriter* w) {
  w->Put<uint64_t>(cks.size());
  for (const Checkpoint& c : cks) {
    AFB_CHECK_EQ(int64_t(c.params.size()), params.size(),
                 "SavePlannerFile: checkpoint {} has the wrong parameter count", c.update);
    w->Put<int64_t>(c.update);
    w->Put<double>(c.train_loss);
    w->Put<double>(c.valid_loss);
    std::copy(c.params.begin(), c.params.end(), params.params());
    nn::WriteParams(params, w);
  }
}

template <typename Params>
std::vector<Checkpoint> GetCheckpoints(Params& params, BinaryReader* r) {
  const uint64_t n = r->Get<uint64_t>();
  if (n == 0 || n > 1000) Fail("{}: corrupt planner file: {} checkpoints", r->what(), n);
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

// Checkpoint `index`'s weights into `net`.
template <typename Net>
void CopyWeights(const PlannerFile& f, int index, Net* net) {
  const std::vector<float>& p = f.checkpoints[index].params;
  AFB_CHECK_EQ(int64_t(p.size()), net->params().size(), "checkpoint parameter count");
  std::copy(p.begin(), p.end(), net->params().params());
}

// --- AFDT and AF-Imitation: one trainer and file part, told apart by use_rtg ---
// Their part: architecture, training config, dataset hash, statistics, RTG target and scale,
// checkpoints.

void PutAfdtConfig(const AfdtConfig& c, BinaryWriter* w) {
  for (int v : {c.state_dim, c.hidden, c.blocks, c.heads, c.context_len, c.max_timestep})
    w->Put<int32_t>(v);
  w->Put<double>(c.dropout);
  w->Put<uint8_t>(c.use_rtg);
}

AfdtConfig GetAfdtConfig(BinaryReader* r) {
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

void WriteAfdt(const PlannerFile& f, BinaryWriter* w) {
  const AfdtPayload& p = f.afdt();
  PutAfdtConfig(p.model, w);
  PutProvenance(f, w);
  for (const auto* v :
       {&p.stats.state_mean, &p.stats.state_std, &p.stats.delta_mean, &p.stats.delta_std})
    w->PutVector(*v);
  w->Put<double>(p.stats.rtg_target);
  w->Put<double>(p.stats.rtg_scale);
  AfdtNet<float> net(p.model);  // layout for the weights
  PutCheckpoints(f.checkpoints, net.params(), w);
}

void ReadAfdt(BinaryReader* r, PlannerFile* f) {
  AfdtPayload p;
  p.model = GetAfdtConfig(r);
  GetProvenance(r, f);
  const uint64_t D = p.model.state_dim;
  for (auto* v :
       {&p.stats.state_mean, &p.stats.state_std, &p.stats.delta_mean, &p.stats.delta_std}) {
    r->GetVector(v, D);
    if (v->size() != D)
      Fail("{}: corrupt planner file: statistics of size {}, not {}", r->what(), v->size(), D);
  }
  p.stats.rtg_target = r->Get<double>();
  p.stats.rtg_scale = r->Get<double>();
  AfdtNet<float> net(p.model);
  f->checkpoints = GetCheckpoints(net.params(), r);
  f->payload = std::move(p);
}

PretrainConfig AfdtConfigFor(const TaskSpec& task, bool use_rtg, int state_dim,
                             const PretrainRequest& r) {
  PretrainConfig c = DefaultPretrainConfig(task, use_rtg);
  if (r.updates > 0) c.updates = r.updates;
  c.seed = r.seed;
  c.threads = r.threads;
  c.model.state_dim = state_dim;
  return c;
}

PlannerKind AfdtKind(const std::string& kind, bool use_rtg) {
  PlannerKind k;
  k.name = kind;
  k.loss = "L1";
  k.train_config = [use_rtg](const TaskSpec& task, int state_dim, const PretrainRequest& r) {
    return AfdtConfigFor(task, use_rtg, state_dim, r).Describe();
  };
  k.pretrain = [kind, use_rtg](const TaskSpec& task, const data::ActionFreeView& view,
                               const PretrainRequest& r, const PretrainProgress& progress,
                               std::string* path) {
    return PretrainToCache(task, kind, view, AfdtConfigFor(task, use_rtg, view.obs_dim(), r),
                           progress, path, r.state)
        .checkpoints;
  };
  k.write = WriteAfdt;
  k.read = ReadAfdt;
  k.make = [](const PlannerFile& f, int index,
              const PlannerLoadOptions& o) -> std::unique_ptr<Planner> {
    const AfdtPayload& p = f.afdt();
    auto net = std::make_shared<AfdtNet<float>>(p.model);
    CopyWeights(f, index, net.get());
    return std::make_unique<AfdtPlanner>(std::move(net), p.stats, o.planner);
  };
  k.held_out = [](const data::ActionFreeView& view, uint64_t seed) {
    return AfdtSplit(view, seed).valid;
  };
  return k;
}

// --- AFTT ---
// Its part: architecture, training config, dataset hash, discretiser bins (low and high edges of
// state_dim + 2 dims), state std, checkpoints.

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

void WriteTt(const PlannerFile& f, BinaryWriter* w) {
  const TtPayload& p = f.tt();
  PutTtConfig(p.model, w);
  PutProvenance(f, w);
  w->PutVector(p.disc.lo());
  w->PutVector(p.disc.hi());
  w->PutVector(p.state_std);
  TtNet<float> net(p.model);  // layout for the weights
  PutCheckpoints(f.checkpoints, net.params(), w);
}

void ReadTt(BinaryReader* r, PlannerFile* f) {
  TtPayload p;
  p.model = GetTtConfig(r);
  GetProvenance(r, f);
  const uint64_t M = p.model.transition_dim(), D = p.model.state_dim;
  std::vector<float> lo, hi;
  r->GetVector(&lo, M);
  r->GetVector(&hi, M);
  r->GetVector(&p.state_std, D);
  if (lo.size() != M || hi.size() != M || p.state_std.size() != D)
    Fail("{}: corrupt planner file: bins for {} / {} dims and std for {}, expected {} and {}",
         r->what(), lo.size(), hi.size(), p.state_std.size(), M, D);
  try {
    p.disc = Discretizer(std::move(lo), std::move(hi), p.model.bins);
  } catch (const Error& e) {
    Fail("{}: corrupt planner file: {}", r->what(), e.what());
  }
  TtNet<float> net(p.model);
  f->checkpoints = GetCheckpoints(net.params(), r);
  f->payload = std::move(p);
}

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
    return TtPretrainToCache(task, view, TtConfigFor(task, view.obs_dim(), r), progress, path,
                             r.state)
        .checkpoints;
  };
  k.write = WriteTt;
  k.read = ReadTt;
  k.make = [](const PlannerFile& f, int index,
              const PlannerLoadOptions& options) -> std::unique_ptr<Planner> {
    const TtPayload& p = f.tt();
    TtPlannerOptions o = options.tt;
    o.threads = options.planner.threads;
    // The search must fit the model's window (TtPlanner checks it too; this names the flags).
    o.search.CheckFits(p.model.context_len, fmt::format("the {} tt planner's model", f.task));
    auto net = std::make_shared<TtNet<float>>(p.model);
    CopyWeights(f, index, net.get());
    return std::make_unique<TtPlanner>(std::move(net), p.disc, p.state_std, o);
  };
  k.held_out = [](const data::ActionFreeView& view, uint64_t seed) {
    return AfttSplit(view, seed).valid;
  };
  return k;
}

}  // namespace

const std::vector<PlannerKind>& PlannerKinds() {
  static const std::vector<PlannerKind> kinds = {AfdtKind("afdt", /*use_rtg=*/true),
                                                 AfdtKind("imi", /*use_rtg=*/false), TtKind()};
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
  const std::string data_path = data::FindDatasetFile(task.name, task.d4rl_file);
  const data::ActionFreeView view =
      data::ReadActionFreeView(data_path, envs::MakeEnvSpec(task.env).obs_dim);
  return LoadCachedPlanner(task, kind_name, view, data_path, /*dataset_flag=*/false, options,
                           provenance);
}

std::unique_ptr<Planner> LoadCachedPlanner(const TaskSpec& task, const std::string& kind_name,
                                           const data::ActionFreeView& view,
                                           const std::string& data_path, bool dataset_flag,
                                           const PlannerLoadOptions& options,
                                           PlannerProvenance* provenance) {
  const PlannerKind& kind = FindPlannerKind(kind_name);
  PretrainRequest request;
  request.updates = options.updates;
  request.seed = options.seed;
  const uint64_t key =
      PlannerKey(view.content_hash(), kind.train_config(task, view.obs_dim(), request));
  const std::string path = PlannerCachePath(task.name, kind.name, key);
  std::string extra;
  if (dataset_flag) extra += " --dataset " + data_path;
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
  const PlannerFile f = LoadPlannerFile(path, kind.name);
  const int index = SelectCheckpoint(f, options.checkpoint);
  std::unique_ptr<Planner> planner = MakePlanner(f, index, options);
  if (provenance != nullptr) provenance->checkpoint_update = f.checkpoints[index].update;
  return planner;
}

}  // namespace afb::planners
