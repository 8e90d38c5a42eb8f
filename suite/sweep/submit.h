// Running a sweep: which cells still need to run (not complete, not running or queued now) and
// the pretraining jobs they need, handed to the local backend or to Slurm; and the report over
// the sweep folder's run folders.
#pragma once

#include <string>
#include <vector>

#include "suite/sweep/manifest.h"

namespace afb::sweep {

struct SubmitOptions {
  std::string backend;  // local | slurm
  SlurmOptions slurm;
  int jobs = 0;     // local: cells at a time (0: one per core)
  int threads = 0;  // local: threads per cell and per pretraining job (0: cores / jobs)
  bool dry_run = false, wait = false;
  std::vector<int> only;  // --cells (empty: all)
  std::string progress = "auto";
};

// Runs (local) or submits (slurm) the cells of `o.only` (all when empty) that are not complete;
// with nothing left to run, writes the report unless a cell still runs.
void Submit(Manifest m, const std::string& dir, const SubmitOptions& o);

// `afbench report` over the sweep folder's run folders, into DIR/report/.
void WriteSweepReport(const Manifest& m, const std::string& dir);

// The command line of that report, with `self` as the afbench binary (the last unit of work of
// both backends).
std::vector<std::string> ReportArgv(const Manifest& m, const std::string& dir,
                                    const std::string& self);

}  // namespace afb::sweep
