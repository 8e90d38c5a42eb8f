// The run folders a report reads, from one machine's runs, a cluster's or a partial sweep.
//
// A run folder is a folder with a progress.csv (MetricSink rows). Besides the rows the report
// reads, when present: config.json (preset, budget, commit: the protocol line of each table),
// checkpoint/LATEST or, in a committed folder without checkpoints, events.log's "finish step=N"
// line (finished or not), pretrain.json (written by `afbench run`: which planner the
// run used and how long its pretraining took), trajectories.csv (maze tasks: evaluation paths
// and planner targets) and failed.json (the run diverged: listed, never scored).
#pragma once

#include <cstdint>
#include <set>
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
inline constexpr const char* kReportPlannerWaitUs = "time/planner_wait_us";
inline constexpr const char* kReportEnvUs = "time/env_us";
inline constexpr const char* kReportEvalS = "time/eval_s";

// What a report knows about one run folder.
struct RunInfo {
  std::string dir;
  std::string task, method, env;  // task and method as in the rows; env from config.json
  int seed = 0;
  std::string preset, commit;  // "" when config.json does not say
  int64_t total_steps = 0, eval_every = 0;
  int eval_episodes = 0;
  int train_every = 0;     // env steps per gradient step; 0 when config.json does not say
  int64_t steps_done = 0;  // last env_step with a row
  bool finished = false;   // checkpoint/LATEST or events.log's finish line reached total_steps
  double wall_s = 0;       // sum over evaluation intervals of steps / (env steps/s)
  // From pretrain.json (guided runs of `afbench run`).
  std::string planner;
  int64_t planner_updates = 0;
  double pretrain_s = -1;           // < 0: not recorded
  int64_t pretrain_timed_from = 0;  // > 0: pretrain_s times a resumed pretraining from there
  bool has_trajectories = false;
  // The machines its sessions ran on: events.log's start, resume and extend events (empty when
  // they do not say, as in runs made before afbench recorded it).
  std::set<std::string> machines;
  // A SAC run shown beside another dataset of its env (reports/shared_runs.h): the task whose
  // folder it is; "" for the folder's own run.
  std::string shared_from;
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
// The runs sorted by task, method (paper order) and seed, with SAC's runs shown beside the other
// datasets of their env (ShareSacRuns, reports/shared_runs.h); the same (task, method, seed) in
// two folders is an error.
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

}  // namespace afb::reports
