// The manifest of a sweep folder (sweep.json): the cells, the pretraining jobs they need, the
// preset and settings they run with, the backend's resources; read back, checked, and turned
// into the runner's view of a cell. README.md has the layout of the folder.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "suite/presets.h"
#include "suite/runner.h"

namespace afb::sweep {

// sweep.json's format: a manifest of another format, or of another afbench version, is refused.
inline constexpr int kManifestFormat = 1;

struct SlurmOptions {
  std::string partition, time, mem;  // "" = the cluster's default
  int cpus_per_task = 1;
};

struct PretrainJob {
  std::string task, planner;  // planner kind: afdt | imi | tt
};

struct SweepCell {
  std::string task, method;  // task and method CLI names
  int seed = 0;
  int64_t total_steps = 0;
  std::string dir;    // run folder, relative to the sweep folder
  int pretrain = -1;  // index of the pretraining job it needs, -1: none
};

struct Manifest {
  int format = kManifestFormat;
  std::string version = AFB_VERSION, commit, name, created, command;
  std::string preset;
  int64_t steps = 0;   // --steps (0: the preset's per task)
  TtSearch tt_search;  // the af-guide-tt cells' beam search (the preset's, --tt-* over it)
  // train settings over the preset's for every cell (--set key=value), in the order given
  std::vector<std::pair<std::string, std::string>> set;
  std::vector<std::string> tasks, methods;
  std::vector<int> seeds;
  std::string backend;
  SlurmOptions slurm;
  std::vector<PretrainJob> pretrain;
  std::vector<SweepCell> cells;

  // The text of sweep.json.
  std::string ToJson() const;
};

// DIR/sweep.json.
std::string ManifestPath(const std::string& dir);

// Reads DIR/sweep.json; a manifest of another afbench version or format is refused, and so is a
// cell whose folder is not inside the sweep folder or whose pretraining job does not exist.
Manifest LoadManifest(const std::string& dir);

// The runner's view of cell i of the sweep in `dir`.
runner::CellSpec Spec(const Manifest& m, const std::string& dir, int i);

// "maze2d-medium AF-Guide seed 1".
std::string CellName(const SweepCell& c);

// "8 cells (2 tasks x 2 methods x 2 seeds)", singular where a count is 1.
std::string CellShape(const Manifest& m);

// The first difference between the cells a folder's manifest holds and the ones asked for; ""
// when they are the same.
std::string CellsDiffer(const Manifest& have, const Manifest& want);

}  // namespace afb::sweep
