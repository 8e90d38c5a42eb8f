// Comparison reports from any set of run folders (one machine's, a cluster's, a partial sweep).
//
// A run folder is a folder with a progress.csv (MetricSink rows). Besides the rows the report
// reads, when present: config.json (preset, budget, commit: the protocol line of each table),
// checkpoint/LATEST (finished or not), pretrain.json (written by `afbench run`: which planner the
// run used and how long its pretraining took) and trajectories.csv (maze tasks: evaluation paths
// and planner targets). It writes into one output folder:
//   summary.md                 final / best-so-far scores, AUC, IQM with CIs, ablation views
//   timing.md                  wall time, env steps/s, update ms, planner µs, pretraining
//   claims.md                  the paper's claims, each checked on the runs present
//   curves-<task>.svg          score (or return) against env steps, mean ± std band per method
//   trajectories-<task>.svg    maze tasks: the maze, evaluation paths, planner targets
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "reports/metric_sink.h"

namespace afb::reports {

// Metric names the report reads beyond the eval ones (algos/online/online_loop.h writes them).
inline constexpr const char* kReportEvalScore = "eval/normalized_score";
inline constexpr const char* kReportEvalReturn = "eval/return";
inline constexpr const char* kReportEvalSuccess = "eval/success_rate";
inline constexpr const char* kReportStepsPerSecond = "time/env_steps_per_s";
inline constexpr const char* kReportUpdateMs = "time/update_ms";
inline constexpr const char* kReportPlannerUs = "time/planner_us";

// What a report knows about one run folder.
struct RunInfo {
  std::string dir;
  std::string task, method, env;  // task and method as in the rows; env from config.json
  int seed = 0;
  std::string preset, commit;  // "" when config.json does not say
  int64_t total_steps = 0, eval_every = 0;
  int eval_episodes = 0;
  int64_t steps_done = 0;  // last env_step with a row
  bool finished = false;   // checkpoint/LATEST reached total_steps
  double wall_s = 0;       // sum over evaluation intervals of steps / (env steps/s)
  // From pretrain.json (guided runs of `afbench run`).
  std::string planner;
  int64_t planner_updates = 0;
  double pretrain_s = -1;  // < 0: not recorded
  bool has_trajectories = false;
};

// Folders holding a progress.csv at or below each root, sorted; a missing root is an error.
std::vector<std::string> FindRunFolders(const std::vector<std::string>& roots);

struct ReportData {
  std::vector<RunInfo> runs;
  std::vector<MetricRow> rows;  // every row of every run folder
  // Runs whose folder is marked failed (failed.json: a non-finite loss or parameter): never
  // scored, listed instead ("<dir>: diverged at env step N (quantity)").
  std::vector<std::string> diverged;
};
ReportData LoadRunFolders(const std::vector<std::string>& run_dirs);

// One row of trajectories.csv: method,episode,step,x,y,goal_x,goal_y (goal = the planner's
// target s̃(t+1) xy; NaN or empty when there is none).
struct TrajectoryPoint {
  std::string method;
  int episode = 0;
  int64_t step = 0;
  double x = 0, y = 0, goal_x = 0, goal_y = 0;
};
std::vector<TrajectoryPoint> ReadTrajectories(const std::string& path);

// One method's panel of a trajectories plot.
struct TrajectoryPanel {
  std::string method;
  int seed = 0;  // -1: a path that is not a seed's (the panel is labelled by method alone)
  std::vector<TrajectoryPoint> points;
};
// The maze of `env` ("maze2d-umaze", "antmaze-medium", ...) once per panel, with each panel's
// paths (episode 0 drawn bold) and episode 0's planner targets as dots, and `caption` under
// them (empty: the final evaluation's caption). Throws afb::Error for an env without a maze.
std::string TrajectoriesSvg(const std::string& env, const std::string& title,
                            const std::vector<TrajectoryPanel>& panels,
                            const std::string& caption = "");

struct ReportOptions {
  std::string out_dir;
  std::string title = "afbench results";
  std::string command;  // the command line that made the runs or the report (recorded)
  int last_k = 3;       // evaluations averaged for the final score
  int bootstrap_samples = 2000;
};

std::string SummaryMarkdown(const ReportData& data, const ReportOptions& options);
std::string TimingMarkdown(const ReportData& data, const ReportOptions& options);
// The paper's claims (learning speed against SAC, the ablations, antmaze success), each checked
// per task on the runs present with a Welch t interval of the difference; untested claims say
// so.
std::string ClaimsMarkdown(const ReportData& data, const ReportOptions& options);
// Writes every file listed in the header comment; returns their paths.
std::vector<std::string> WriteReport(const ReportData& data, const ReportOptions& options);

}  // namespace afb::reports
