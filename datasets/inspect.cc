#include "datasets/inspect.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "datasets/action_free_view.h"
#include "datasets/cache.h"

namespace afb::data {
namespace {

std::string MetaText(const MetaValue& v) {
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  if (const auto* i = std::get_if<int64_t>(&v)) return fmt::format("{}", *i);
  if (const auto* x = std::get_if<double>(&v)) return fmt::format("{}", *x);
  const auto& a = std::get<FloatArray>(v);
  return fmt::format("float array of {} values", a.values.size());
}

// Trajectory statistics of a dataset's flags and rewards into a summary.
void AddTrajectoryStats(const OfflineDataset& d, DatasetSummary* s) {
  s->size = d.size;
  s->timeouts_synthesized = d.timeouts_synthesized;
  s->num_terminals = std::count(d.terminals.begin(), d.terminals.end(), 1);
  s->num_timeouts = std::count(d.timeouts.begin(), d.timeouts.end(), 1);
  int64_t kept = 0;
  const std::vector<Trajectory> trajs = FindTrajectories(d.terminals, d.timeouts, d.rewards, &kept);
  s->num_trajectories = static_cast<int64_t>(trajs.size());
  s->dropped_tail = d.size - kept;
  if (trajs.empty()) return;
  double sum = 0, sum_len = 0;
  s->min_length = trajs[0].length;
  s->max_length = trajs[0].length;
  s->return_min = trajs[0].episode_return;
  s->return_max = trajs[0].episode_return;
  for (const Trajectory& t : trajs) {
    sum += t.episode_return;
    sum_len += static_cast<double>(t.length);
    s->num_terminated += t.terminated ? 1 : 0;
    s->min_length = std::min(s->min_length, t.length);
    s->max_length = std::max(s->max_length, t.length);
    s->return_min = std::min(s->return_min, t.episode_return);
    s->return_max = std::max(s->return_max, t.episode_return);
  }
  const double n = static_cast<double>(trajs.size());
  s->return_mean = sum / n;
  s->mean_length = sum_len / n;
  double var = 0;
  for (const Trajectory& t : trajs)
    var += (t.episode_return - s->return_mean) * (t.episode_return - s->return_mean);
  s->return_std = std::sqrt(var / n);
}

// numpy's spelling: (5000,), (5000, 11), ().
std::string ShapeText(const std::vector<int64_t>& shape) {
  if (shape.size() == 1) return fmt::format("({},)", shape[0]);
  return fmt::format("({})", fmt::join(shape, ", "));
}

std::string StorageText(const H5DatasetInfo& k) {
  std::string out = k.chunked ? "chunked" : "contiguous";
  if (k.gzip) out += " gzip";
  if (k.fletcher32) out += " fletcher32";
  return out;
}

}  // namespace

std::string RecordedTask(const std::string& path, const Metadata& metadata) {
  if (const auto it = metadata.find(kMetaTask); it != metadata.end())
    if (const auto* s = std::get_if<std::string>(&it->second)) return *s;
  const std::string sidecar = SidecarPath(path);
  std::error_code ec;
  if (!std::filesystem::exists(sidecar, ec)) return "";
  try {
    const auto j = nlohmann::json::parse(ReadFile(sidecar));
    return j.value("task", "");
  } catch (const std::exception&) {
    return "";  // an unreadable sidecar only loses the hint
  }
}

DatasetSummary SummarizeDatasetFile(const std::string& path) {
  // Everything is read (and so checked: finite values, checksums, damaged chunks).
  const OfflineDataset d = ReadDataset(path);

  DatasetSummary s;
  s.path = path;
  const Hdf5File file = Hdf5File::OpenRead(path);
  for (const std::string& key : file.ListDatasets()) s.keys.push_back(file.Describe(key));
  for (const H5DatasetInfo& k : s.keys) {
    if (k.key == "observations" && k.shape.size() == 2) s.obs_dim = static_cast<int>(k.shape[1]);
    if (k.key == "actions" && k.shape.size() == 2) s.act_dim = static_cast<int>(k.shape[1]);
  }
  s.content_hash = file.GetStringAttribute("", kAttrContentHash).value_or("");
  AddTrajectoryStats(d, &s);
  for (const auto& [name, value] : d.metadata)
    if (!std::holds_alternative<FloatArray>(value)) s.metadata.emplace_back(name, MetaText(value));
  s.task = RecordedTask(path, d.metadata);
  return s;
}

std::string FormatSummary(const DatasetSummary& s, const TaskSpec* task) {
  std::string out;
  const auto line = [&out](const std::string& label, const std::string& text) {
    out += fmt::format("{:<10}{}\n", label, text);
  };
  line("file", s.path);
  if (!s.task.empty() || task) line("task", task ? task->name : s.task);
  line("size", fmt::format("{} transitions, obs dim {}, act dim {}", s.size, s.obs_dim, s.act_dim));

  // Keys with shapes, dtypes and storage.
  line("keys", "");
  for (const H5DatasetInfo& k : s.keys) {
    if (k.key.rfind("metadata/", 0) == 0) continue;
    out += fmt::format("  {:<22} {:<16} {:<8} {}\n", k.key, ShapeText(k.shape), k.dtype,
                       StorageText(k));
  }
  const int64_t num_meta = std::count_if(
      s.keys.begin(), s.keys.end(), [](const auto& k) { return k.key.rfind("metadata/", 0) == 0; });
  if (num_meta > 0) out += fmt::format("  metadata/*: {} entries\n", num_meta);

  // Episodes by D4RL's split rule.
  line("episodes",
       fmt::format("{} ({} end on a terminal, {} on a timeout); {} terminal and {} timeout "
                   "flags{}",
                   s.num_trajectories, s.num_terminated, s.num_trajectories - s.num_terminated,
                   s.num_terminals, s.num_timeouts,
                   s.timeouts_synthesized ? " (no timeouts key: every-1000-steps rule)" : ""));
  if (s.dropped_tail > 0)
    line("", fmt::format("{} trailing transitions end no episode and are dropped", s.dropped_tail));
  if (s.num_trajectories > 0) {
    line("length",
         fmt::format("min {} / mean {:.1f} / max {}", s.min_length, s.mean_length, s.max_length));
    line("return", fmt::format("{:.2f} ± {:.2f} (min {:.2f}, max {:.2f})", s.return_mean,
                               s.return_std, s.return_min, s.return_max));
    if (task && task->scored()) {
      const double range = task->ref_max - task->ref_min;
      line("score", fmt::format("{:.1f} ± {:.1f} (D4RL normalised ×100, reference {} .. {})",
                                NormalizedScore(*task, s.return_mean), 100.0 * s.return_std / range,
                                task->ref_min, task->ref_max));
    }
  }
  for (const auto& [name, text] : s.metadata) line("metadata", fmt::format("{} = {}", name, text));
  if (!s.content_hash.empty()) line("hash", s.content_hash);
  return out;
}

ValidationReport ValidateDatasetFile(const std::string& path, const DatasetExpectations& expect,
                                     const DatasetCheck& extra) {
  ValidationReport report;
  const auto problem = [&](const std::string& msg) {
    report.problems.push_back(fmt::format("{}: {}", path, msg));
  };

  // Keys, N, dtypes, finite values, checksums: everything the reader checks.
  const OfflineDataset d = ReadDatasetCollecting(path, ReadOptions{}, &report.problems);
  if (d.size == 0 && !report.problems.empty()) return report;

  // Dims against the task's env.
  const auto dim = [&](const char* what, int have, int want, bool present) {
    if (want > 0 && present && have != want)
      problem(fmt::format("wrong {}: file has {}, the task's env has {}", what, have, want));
  };
  dim("obs dim", d.obs_dim, expect.obs_dim, d.obs_dim > 0);
  dim("act dim", d.act_dim, expect.act_dim, d.act_dim > 0);
  dim("infos/qpos dim", d.nq, expect.nq, !d.qpos.empty());
  dim("infos/qvel dim", d.nv, expect.nv, !d.qvel.empty());
  dim("infos/goal dim", d.goal_dim, expect.goal_dim, !d.goals.empty());

  // Dtypes worth a remark (accepted, converted on load).
  try {
    const Hdf5File file = Hdf5File::OpenRead(path);
    for (const std::string& key : file.ListDatasets()) {
      if (key.rfind("metadata/", 0) == 0) continue;
      const H5DatasetInfo k = file.Describe(key);
      if (k.dtype == "float64")
        report.notes.push_back(fmt::format("{} is float64 (read as float32)", key));
      if ((key == "terminals" || key == "timeouts") && k.dtype != "bool")
        report.notes.push_back(
            fmt::format("{} is {} (read as bool: nonzero = true)", key, k.dtype));
    }
  } catch (const Error&) {
    // already reported by the reader
  }

  // Trajectory statistics.
  if (d.terminals.size() == static_cast<size_t>(d.size) &&
      d.timeouts.size() == static_cast<size_t>(d.size) &&
      d.rewards.size() == static_cast<size_t>(d.size)) {
    DatasetSummary s;
    AddTrajectoryStats(d, &s);
    report.notes.push_back(
        fmt::format("{} transitions, obs dim {}, act dim {}", d.size, d.obs_dim, d.act_dim));
    report.notes.push_back(fmt::format(
        "{} trajectories ({} terminal, {} timeout), length min {} / mean {:.1f} / max {}",
        s.num_trajectories, s.num_terminated, s.num_trajectories - s.num_terminated, s.min_length,
        s.mean_length, s.max_length));
    if (s.num_trajectories > 0)
      report.notes.push_back(
          fmt::format("episode return {:.2f} ± {:.2f}", s.return_mean, s.return_std));
    if (s.dropped_tail > 0)
      report.notes.push_back(
          fmt::format("{} trailing transitions end no episode (dropped)", s.dropped_tail));
    if (d.timeouts_synthesized)
      report.notes.push_back("no timeouts key: episodes cut every 1000 steps (D4RL's rule)");
    if (s.num_trajectories == 0 && d.size > 0)
      problem(
          fmt::format("no complete trajectory: none of the {} transitions is a terminal or "
                      "a timeout",
                      d.size));
  }

  // Extra checks (env replay) only on a dataset that loaded cleanly.
  if (report.ok() && extra) {
    try {
      extra(path, d, &report);
    } catch (const Error& e) {
      problem(e.what());
    }
  }
  return report;
}

}  // namespace afb::data
