#include "datasets/cache.h"

#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "datasets/action_free_view.h"
#include "datasets/hdf5_file.h"

namespace afb::data {
namespace fs = std::filesystem;
namespace {

std::string Home() {
  const char* home = std::getenv("HOME");
  if (home == nullptr || *home == '\0') Fail("HOME is not set; set AFBENCH_DATA to a folder");
  return home;
}

std::string EnvOr(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return (v != nullptr && *v != '\0') ? std::string(v) : fallback;
}

}  // namespace

std::string DatasetCacheDir() { return EnvOr("AFBENCH_DATA", Home() + "/.cache/afbench/datasets"); }

std::vector<std::string> DatasetSearchDirs() {
  std::vector<std::string> dirs{DatasetCacheDir()};
  const std::string d4rl = EnvOr("D4RL_DATASET_DIR", Home() + "/.d4rl/datasets");
  if (d4rl != dirs[0]) dirs.push_back(d4rl);
  return dirs;
}

std::string SidecarPath(const std::string& dataset_path) { return dataset_path + ".json"; }

std::optional<std::string> ProbeDatasetFile(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return fmt::format("{}: no such file", path);
  if (!fs::is_regular_file(path, ec)) return fmt::format("{}: not a regular file", path);
  try {
    // Core keys present, with one N.
    const Hdf5File file = Hdf5File::OpenRead(path);
    int64_t n = -1;
    for (const char* key : {"observations", "actions", "rewards", "terminals"}) {
      if (!file.HasDataset(key)) return fmt::format("{}: missing key '{}'", path, key);
      const H5DatasetInfo info = file.Describe(key);
      const int64_t rows = info.shape.empty() ? -1 : info.shape[0];
      if (n < 0) n = rows;
      if (rows != n)
        return fmt::format("{}: mismatched N: '{}' has {} rows but 'observations' has {}", path,
                           key, rows, n);
    }
    // An afbench file records N: a file cut short says so here.
    if (const auto attr = file.GetIntAttribute("", kAttrNumTransitions); attr && *attr != n)
      return fmt::format("{}: incomplete file: it records {} transitions but holds {}", path, *attr,
                         n);
  } catch (const Error& e) {
    return std::string(e.what());
  }
  return std::nullopt;
}

std::string FindDatasetFile(const std::string& task_name, const std::string& d4rl_file) {
  std::vector<std::string> looked;
  std::vector<std::string> unusable;
  for (const std::string& dir : DatasetSearchDirs()) {
    std::string candidate = (fs::path(dir) / d4rl_file).string();
    looked.push_back(dir);
    std::error_code ec;
    if (!fs::exists(candidate, ec)) continue;
    const auto problem = ProbeDatasetFile(candidate);
    if (!problem) return candidate;
    unusable.push_back(*problem);
  }
  const std::string how = fmt::format(
      "run `afbench dataset make --task {0}` or `afbench dataset import FILE --task "
      "{0}`",
      task_name);
  if (!unusable.empty())
    Fail("dataset for task '{}' is unusable ({}); {}", task_name, fmt::join(unusable, "; "), how);
  Fail("no dataset for task '{}': {} is not in {}; {}", task_name, d4rl_file,
       fmt::join(looked, " or "), how);
}

ImportResult ImportDataset(const std::string& source, const std::string& task_name,
                           const std::string& d4rl_file, const DatasetExpectations& expect,
                           ImportMode mode) {
  // Validate everything; keep the hash and counts of the data as afbench reads it.
  ImportResult result;
  const DatasetCheck capture = [&](const std::string&, const OfflineDataset& d, ValidationReport*) {
    result.content_hash = HashToHex(ContentHash(d));
    result.size = d.size;
    int64_t kept = 0;
    result.num_trajectories =
        static_cast<int64_t>(FindTrajectories(d.terminals, d.timeouts, d.rewards, &kept).size());
  };
  const ValidationReport report = ValidateDatasetFile(source, expect, capture);
  if (!report.ok()) {
    if (report.problems.size() == 1) Fail("cannot import: {}", report.problems[0]);
    Fail("cannot import: {} (and {} more; `afbench dataset validate {}` lists them)",
         report.problems[0], report.problems.size() - 1, source);
  }

  // Copy or link into the cache under D4RL's name, atomically.
  const std::string dest = (fs::path(DatasetCacheDir()) / d4rl_file).string();
  const std::string abs_source = fs::absolute(source).lexically_normal().string();
  std::error_code ec;
  const bool same = fs::exists(dest, ec) && fs::equivalent(source, dest, ec);
  if (!same) {
    AtomicPath target(dest);
    if (mode == ImportMode::kCopy) {
      fs::copy_file(source, target.tmp_path(), fs::copy_options::overwrite_existing, ec);
      if (ec) Fail("cannot copy {} to {}: {}", source, target.tmp_path(), ec.message());
    } else {
      fs::create_symlink(abs_source, target.tmp_path(), ec);
      if (ec) Fail("cannot link {} from {}: {}", abs_source, target.tmp_path(), ec.message());
    }
    target.Commit();
  }

  // The sidecar: where it came from and what it holds.
  nlohmann::json j;
  j["source"] = abs_source;
  j["task"] = task_name;
  j["d4rl_file"] = d4rl_file;
  j["mode"] = same ? "in-place" : (mode == ImportMode::kCopy ? "copy" : "symlink");
  j["content_hash"] = result.content_hash;
  j["num_transitions"] = result.size;
  j["num_trajectories"] = result.num_trajectories;
  j["recipe"] = "d4rl-import";
  j["seed"] = nullptr;  // imported data was not made with an afbench seed
  j["afbench_version"] = AFB_VERSION;
  result.path = dest;
  result.sidecar_path = SidecarPath(dest);
  WriteFileAtomic(result.sidecar_path, j.dump(2) + "\n");
  return result;
}

}  // namespace afb::data
