// Shared helpers for the dataset tests: a toy dataset with values exact in float32 (the same
// formulas as h5py_check.py), temporary folders, and running the h5py helper script.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/atomic_file.h"
#include "datasets/offline_dataset.h"

namespace afb::data::testing_util {

// obs[i][d] = i + d/4, act[i][a] = (i % 7)/8 - a, reward = i/2, terminal every 13th step,
// timeout every 20th step unless terminal.
inline OfflineDataset MakeToyDataset(int64_t n, int obs_dim, int act_dim) {
  OfflineDataset d;
  d.size = n;
  d.obs_dim = obs_dim;
  d.act_dim = act_dim;
  d.observations.resize(n * obs_dim);
  d.actions.resize(n * act_dim);
  d.rewards.resize(n);
  d.terminals.resize(n);
  d.timeouts.resize(n);
  for (int64_t i = 0; i < n; ++i) {
    for (int k = 0; k < obs_dim; ++k) d.observations[i * obs_dim + k] = i + 0.25f * k;
    for (int a = 0; a < act_dim; ++a)
      d.actions[i * act_dim + a] = static_cast<float>(i % 7) * 0.125f - a;
    d.rewards[i] = 0.5f * i;
    d.terminals[i] = i % 13 == 12;
    d.timeouts[i] = (i % 20 == 19) && !d.terminals[i];
  }
  d.metadata[kMetaRecipe] = std::string("toy");
  d.metadata[kMetaSeed] = int64_t{7};
  return d;
}

// A fresh, empty folder for one test.
inline std::string TempDir(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string dir = ::testing::TempDir() + "afb_datasets_" + info->test_suite_name() + "_" +
                          info->name() + "_" + name;
  std::filesystem::remove_all(dir);
  MakeDirs(dir);
  return dir;
}

// Runs tests/datasets/h5py_check.py with Debian's python (which has h5py); returns its exit
// code and puts its output in *output.
inline int RunH5pyCheck(const std::string& args, std::string* output) {
  const std::string script = std::string(AFB_SOURCE_DIR) + "/tests/datasets/h5py_check.py";
  const std::string out_file = ::testing::TempDir() + "afb_h5py_check.out";
  const std::string cmd = "/usr/bin/python3 " + script + " " + args + " > " + out_file + " 2>&1";
  const int rc = std::system(cmd.c_str());
  *output = ReadFile(out_file);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

inline bool HaveH5py() {
  return std::system("/usr/bin/python3 -c 'import h5py' > /dev/null 2>&1") == 0;
}

}  // namespace afb::data::testing_util
