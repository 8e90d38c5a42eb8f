// The across-task view of a report whose runs span two or more tasks with a D4RL normalized
// score: per method, the final scores of all its runs pooled over those tasks, summarised by the
// interquartile mean, mean and median, and the performance profile (the fraction of runs scoring
// above each threshold tau), each with a 95% stratified-bootstrap interval: every resample redraws
// each task's runs with replacement from that task alone, so tasks keep their run counts.
//
// A run's score is its final score of summary.md (the mean of its last `last_k` evaluations of
// eval/normalized_score); diverged runs are not among the runs (LoadRunFolders), and a run shown
// beside other datasets of its env (reports/shared_runs.h) counts under its own task alone.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "reports/aggregate.h"
#include "reports/report.h"

namespace afb::reports {

// The bootstrap seed of the view: each method's resamples come from SeedFor(this, method), so a
// method's intervals do not depend on which other methods the report holds.
inline constexpr uint64_t kAcrossTasksSeed = 0;
// Thresholds of the performance profile.
inline constexpr int kProfileThresholds = 101;

struct MethodAcrossTasks {
  std::string method;
  std::vector<std::string> tasks;           // the scored tasks it ran on
  std::vector<std::vector<double>> strata;  // per task: each run's final score, in seed order
  PooledEstimates scores;
};

// One method beside SAC on the tasks both ran with runs of their own (rows over different task
// sets do not compare): each side's IQM over those tasks, and the difference of the IQMs with
// its 95% interval over independent stratified resamples of the two sides.
struct BesideSac {
  std::string method;
  std::vector<std::string> tasks;  // both ran them, in name order
  std::vector<std::vector<double>> strata, sac_strata;
  Estimate iqm, sac_iqm, difference;  // difference: method - SAC
};

struct AcrossTasksView {
  std::vector<std::string> tasks;          // the tasks with a normalized score, in name order
  std::vector<const RunInfo*> runs;        // their runs
  std::vector<double> taus;                // the profile's thresholds, ascending
  std::vector<MethodAcrossTasks> methods;  // paper order
  // Each other method beside SAC where they share 2 or more tasks and some method ran a task
  // the other did not (paper order).
  std::vector<BesideSac> beside_sac;
  int samples = 0;  // bootstrap resamples per method
  // Runs shown beside a task they were not run on (reports/shared_runs.h), left out of the pool:
  // "SAC on halfcheetah-medium-replay (the runs of halfcheetah-medium)".
  std::vector<std::string> left_out;
  bool Shown() const { return tasks.size() >= 2; }
};
// The view of `data` (methods empty unless Shown()). The runs are scored with
// `options.last_k` and resampled `options.bootstrap_samples` times per method.
AcrossTasksView AcrossTasksOf(const ReportData& data, const ReportOptions& options);

// `count` (>= 2) thresholds evenly spaced from below the lowest score to the highest, the ends
// rounded out to a step of about a tenth of the range (1, 2 or 5 times a power of ten): the
// profile is 1 at the first and 0 at the last.
std::vector<double> ProfileThresholds(const std::vector<double>& scores, int count);

// summary.md's section "Across tasks" (the table, what it rests on, the profile plot's link).
std::string AcrossTasksMarkdown(const AcrossTasksView& view, const ReportOptions& options);
// across-tasks.csv: one row per (method, statistic) with its interval, tasks and runs per task.
std::string AcrossTasksCsv(const AcrossTasksView& view);
// performance-profile.csv: one row per (method, threshold) with its interval.
std::string PerformanceProfileCsv(const AcrossTasksView& view);
// performance-profile.svg.
std::string AcrossTasksProfileSvg(const AcrossTasksView& view);

}  // namespace afb::reports
