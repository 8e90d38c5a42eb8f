// The env replay check of `afbench dataset validate`: setting the task's env to a row's stored
// infos/qpos and infos/qvel must reproduce that row's stored observation (D4RL's
// scripts/check_mujoco_datasets.py checks its files the same way).
#pragma once

#include <cstdint>
#include <string>

#include "datasets/inspect.h"
#include "datasets/offline_dataset.h"

namespace afb::data {

struct ReplayResult {
  int64_t rows_checked = 0;
  double max_abs_error = 0;  // over every checked row and observation dim
  int64_t worst_row = -1;
  int worst_dim = -1;
};

// Replays `num_rows` rows spread evenly over the dataset (first and last included) through
// env `env_name`. The dataset needs observations, infos/qpos and infos/qvel with the env's dims.
ReplayResult ReplayObservations(const OfflineDataset& data, const std::string& env_name,
                                int num_rows);

// A validate check: where infos/qpos and infos/qvel exist, replays rows and reports the max abs
// error as a note, and as a problem when it exceeds `tolerance`. Files without them get a note.
DatasetCheck MakeReplayCheck(const std::string& env_name, int num_rows = 500,
                             double tolerance = 1e-3);

}  // namespace afb::data
