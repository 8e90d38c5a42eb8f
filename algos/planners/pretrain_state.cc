#include "algos/planners/pretrain_state.h"

#include <fmt/format.h>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <string_view>

namespace afb::planners {
namespace {

constexpr std::string_view kMagic = "AFBPTRST";

}  // namespace

std::string PretrainStatePath(const std::string& planner_path) { return planner_path + ".state"; }

void SavePretrainState(const PretrainStateId& id, int64_t update,
                       const std::function<void(BinaryWriter*)>& save_trainer,
                       const TrainProgress& progress) {
  BinaryWriter w;
  // what it belongs to, where it is
  w.Put<uint64_t>(id.key);
  w.PutString(id.train_config);
  w.Put<int64_t>(update);
  // the trainer, then the schedule
  save_trainer(&w);
  w.Put<double>(progress.loss_sum);
  w.Put<int64_t>(progress.loss_n);
  w.Put<uint64_t>(progress.checkpoints.size());
  for (const Checkpoint& c : progress.checkpoints) {
    w.Put<int64_t>(c.update);
    w.Put<double>(c.train_loss);
    w.Put<double>(c.valid_loss);
    w.PutVector(c.params);
  }
  SaveBinaryFile(id.path, kMagic, kPretrainStateVersion, w.bytes());
}

StateLoad LoadPretrainState(const PretrainStateId& id, int64_t updates, int64_t param_count,
                            const std::function<int64_t(BinaryReader*)>& load_trainer,
                            TrainProgress* progress) {
  if (!std::filesystem::exists(id.path)) return StateLoad::kNone;
  try {
    const std::string payload =
        LoadBinaryFile(id.path, kMagic, kPretrainStateVersion, "pretraining state");
    BinaryReader r(payload, id.path);
    // the same pretraining, inside it
    const auto key = r.Get<uint64_t>();
    const std::string config = r.GetString();
    if (key != id.key)
      Fail("{}: the state of another pretraining (cache key {:016x}, not {:016x})", id.path, key,
           id.key);
    if (config != id.train_config)
      Fail("{}: the state of another pretraining (training config '{}', not '{}')", id.path, config,
           id.train_config);
    const auto update = r.Get<int64_t>();
    if (update < 0 || update >= updates)
      Fail("{}: the state is at update {}, outside this pretraining's 0-{}", id.path, update,
           updates - 1);
    // the trainer at that update
    const int64_t step = load_trainer(&r);
    if (step != update)
      Fail("{}: the trainer's state is at update {}, the file's at {}", id.path, step, update);
    // the schedule: loss sums and the checkpoints so far, each before `update`
    TrainProgress p;
    p.loss_sum = r.Get<double>();
    p.loss_n = r.Get<int64_t>();
    const auto n = r.Get<uint64_t>();
    if (p.loss_n < 0 || p.loss_n > update || n > uint64_t(update))
      Fail("{}: corrupt pretraining state: {} losses and {} checkpoints at update {}", id.path,
           p.loss_n, n, update);
    for (uint64_t i = 0; i < n; ++i) {
      Checkpoint c;
      c.update = r.Get<int64_t>();
      c.train_loss = r.Get<double>();
      c.valid_loss = r.Get<double>();
      r.GetVector(&c.params, uint64_t(param_count));
      if (int64_t(c.params.size()) != param_count || c.update <= 0 || c.update > update)
        Fail(
            "{}: corrupt pretraining state: checkpoint {} at update {} with {} parameters "
            "(expected {} at an update up to {})",
            id.path, i, c.update, c.params.size(), param_count, update);
      p.checkpoints.push_back(std::move(c));
    }
    if (r.Remaining() != 0)
      Fail("{}: corrupt pretraining state: data after its end ({} bytes)", id.path, r.Remaining());
    *progress = std::move(p);
    fmt::print("resuming {} pretraining of {} at update {} ({})\n", id.kind, id.task, update,
               id.path);
    std::fflush(stdout);
    return StateLoad::kResumed;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "afbench: warning: %s; the %s pretraining of %s starts from update 0\n",
                 e.what(), id.kind.c_str(), id.task.c_str());
    return StateLoad::kRejected;
  }
}

std::optional<int64_t> SavedPretrainUpdate(const std::string& path) {
  if (!std::filesystem::exists(path)) return std::nullopt;
  try {
    const std::string payload =
        LoadBinaryFile(path, kMagic, kPretrainStateVersion, "pretraining state");
    BinaryReader r(payload, path);
    r.Get<uint64_t>();  // the cache key
    r.GetString();      // the training config
    const auto update = r.Get<int64_t>();
    if (update < 0) return std::nullopt;
    return update;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

void RemovePretrainState(const std::string& path) {
  std::error_code ec;
  std::filesystem::remove(path, ec);
}

}  // namespace afb::planners
