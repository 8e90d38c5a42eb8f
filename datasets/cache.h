// The dataset cache: where datasets live and how a task finds its file.
//
// afbench keeps datasets in $AFBENCH_DATA (default ~/.cache/afbench/datasets) under D4RL's own
// file names ("hopper_medium-v2.hdf5", "maze2d-medium-sparse-v1.hdf5",
// "Ant_maze_u-maze_noisy_multistart_False_multigoal_False_sparse.hdf5"). D4RL's download folder
// ($D4RL_DATASET_DIR, default ~/.d4rl/datasets) is searched after it, so a user who already has
// the real files needs nothing else. `afbench dataset import` registers a file by copying (or
// linking) it into the cache with a sidecar "<name>.json" recording its source and hash.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "datasets/inspect.h"

namespace afb::data {

// $AFBENCH_DATA, else ~/.cache/afbench/datasets.
std::string DatasetCacheDir();
// The cache, then $D4RL_DATASET_DIR (else ~/.d4rl/datasets), in search order.
std::vector<std::string> DatasetSearchDirs();
// "<dataset path>.json".
std::string SidecarPath(const std::string& dataset_path);

// Quick check that a file can serve as a dataset (opens; core keys present with equal N;
// recorded N matches). Returns the problem, or nullopt if usable. Reads no data.
std::optional<std::string> ProbeDatasetFile(const std::string& path);

// Path of the first usable `d4rl_file` in the search folders. Otherwise throws afb::Error
// saying where it looked (and why a file found there is unusable) and how to make one:
// `afbench dataset make --task T` or `afbench dataset import FILE --task T`.
std::string FindDatasetFile(const std::string& task_name, const std::string& d4rl_file);

enum class ImportMode { kCopy, kSymlink };

struct ImportResult {
  std::string path;          // the dataset in the cache
  std::string sidecar_path;  // its json record
  std::string content_hash;  // ContentHash of the data as afbench reads it
  int64_t size = 0;          // transitions
  int64_t num_trajectories = 0;
};

// Validates `source` against `expect` (throws one line per the first problem, with the count of
// others), then copies or symlinks it to <cache>/<d4rl_file> atomically and writes the sidecar
// {source, task, d4rl_file, mode, content_hash, num_transitions, num_trajectories,
//  afbench_version, recipe: "d4rl-import"}.
ImportResult ImportDataset(const std::string& source, const std::string& task_name,
                           const std::string& d4rl_file, const DatasetExpectations& expect,
                           ImportMode mode);

}  // namespace afb::data
