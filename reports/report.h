// Comparison reports from any set of run folders (reports/run_folders.h says what is read).
// `afbench report` writes into one output folder:
//   summary.md                 final / best-so-far scores, AUC, IQM with CIs, ablation views
//   timing.md                  wall time, env steps/s, update ms, planner µs, pretraining
//   claims.md                  the paper's claims, each checked on the runs present
//   curves-<task>.svg          score (or return) against env steps, mean ± std band per method
//   trajectories-<task>.svg    maze tasks: the maze, evaluation paths, planner targets
// and when two or more tasks have a normalized score (reports/across_tasks.h):
//   across-tasks.csv           per method, IQM, mean and median over the pooled runs, 95% CIs
//   performance-profile.csv    per method and threshold tau, the fraction of runs above tau
//   performance-profile.svg    those profiles with their 95% bands
//
// The parts: run_folders (reading the folders), shared_runs (SAC's runs beside every dataset of
// their env), summary, timing, claims (the Markdown files), across_tasks (the across-task view),
// plots (the SVG files), report_common (what the Markdown files share); this file's WriteReport
// writes them all.
#pragma once

#include <string>
#include <vector>

#include "reports/plots.h"  // the plots too, for commands that draw one (afbench planner trace)
#include "reports/run_folders.h"

namespace afb::reports {

// Why a row of claims.md differs from the paper, as the study found it (`afbench report
// --reasons FILE`, reports/claims.h reads the file): printed under that claim's table.
struct ClaimReason {
  int claim = 0;          // the claim's number in claims.md
  std::string task;       // the row's task (an across-datasets row: its first task)
  std::string test;       // text the row's test holds ("AUC", "AF-Guide[Imi]"); "" for every row
  bool measured = false;  // measured, or a guess (printed as one)
  std::string reason;     // Markdown, one paragraph; links relative to the report folder
};

struct ReportOptions {
  std::string out_dir;
  std::string title = "afbench results";
  std::string command;  // the command line that made the runs or the report (recorded)
  int last_k = 3;       // evaluations averaged for the final score
  int bootstrap_samples = 2000;
  // With a reasons file: its reasons under their rows, every contradicted row without one named
  // as such, and a reason that matches no row refused.
  std::string reasons_file;
  std::vector<ClaimReason> reasons;
};

// Writes every file listed in the header comment; returns their paths.
std::vector<std::string> WriteReport(const ReportData& data, const ReportOptions& options);

}  // namespace afb::reports
