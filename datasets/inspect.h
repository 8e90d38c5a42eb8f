// Inspecting and validating dataset files: what `afbench dataset info` and `validate` print.
//
// These take plain numbers (expected dims, score references) rather than a TaskSpec, so the
// dataset layer does not depend on the task registry; suite/cli/cmd_dataset.cc maps a task to
// them.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "datasets/hdf5_file.h"
#include "datasets/offline_dataset.h"
#include "datasets/tasks.h"

namespace afb::data {

// What the task's env says a file must hold; 0 = not checked.
struct DatasetExpectations {
  int obs_dim = 0;
  int act_dim = 0;
  int nq = 0;        // infos/qpos columns, checked when the file has infos/qpos
  int nv = 0;        // infos/qvel columns
  int goal_dim = 0;  // infos/goal columns
};

struct DatasetSummary {
  std::string path;
  std::vector<H5DatasetInfo> keys;  // every dataset in the file, metadata included
  int64_t size = 0;
  int obs_dim = 0;
  int act_dim = 0;
  bool timeouts_synthesized = false;
  int64_t num_terminals = 0;
  int64_t num_timeouts = 0;
  // Trajectories by D4RL's split rule.
  int64_t num_trajectories = 0;
  int64_t num_terminated = 0;  // trajectories that end on a terminal
  int64_t dropped_tail = 0;
  int64_t min_length = 0;
  int64_t max_length = 0;
  double mean_length = 0;
  double return_mean = 0;
  double return_std = 0;  // population std, as numpy
  double return_min = 0;
  double return_max = 0;
  std::vector<std::pair<std::string, std::string>> metadata;  // scalar entries as text
  std::string task;                                           // afbench/task or the sidecar's
  std::string content_hash;                                   // the file's attribute, if any
};

// Reads (and so checks) the whole file; throws one line on a bad file.
DatasetSummary SummarizeDatasetFile(const std::string& path);
// The `dataset info` text; `score` adds normalised scores.
std::string FormatSummary(const DatasetSummary& summary, const TaskSpec* task);

struct ValidationReport {
  std::vector<std::string> problems;  // one line each: "<path>: <problem>"
  std::vector<std::string> notes;     // statistics and remarks, one line each
  bool ok() const { return problems.empty(); }
};

// An extra check run on a dataset that loaded cleanly (the env replay check plugs in here);
// it appends problems ("<path>: ...") and notes. An afb::Error it throws becomes a problem.
using DatasetCheck =
    std::function<void(const std::string& path, const OfflineDataset&, ValidationReport*)>;

// Everything `dataset validate` checks: keys present, equal N, dtypes, finite values,
// checksums, dims against `expect`, trajectory statistics, then `extra` if given.
ValidationReport ValidateDatasetFile(const std::string& path, const DatasetExpectations& expect,
                                     const DatasetCheck& extra = nullptr);

// Task recorded for a file: metadata afbench/task, else the import sidecar's "task", else "".
std::string RecordedTask(const std::string& path, const Metadata& metadata);

}  // namespace afb::data
