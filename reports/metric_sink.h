// MetricSink: one long-format CSV row per (task, method, seed, env_step, metric, value, wall_s).
// Reports are computed from these rows alone, so any set of run folders can be merged.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace afb::reports {

struct MetricRow {
  std::string task;
  std::string method;
  int seed = 0;
  int64_t env_step = 0;
  std::string metric;
  double value = 0.0;
  double wall_s = 0.0;
};

inline constexpr std::string_view kMetricHeader = "task,method,seed,env_step,metric,value,wall_s";

class MetricSink {
 public:
  // Appends to `path` (created with a header if missing). Rows already there with env_step >
  // keep_until_step are dropped first (atomically), so a resumed run continues cleanly from
  // its checkpoint; pass -1 to start empty (the file is replaced).
  MetricSink(std::string path, std::string task, std::string method, int seed,
             int64_t keep_until_step);
  ~MetricSink();
  MetricSink(const MetricSink&) = delete;
  MetricSink& operator=(const MetricSink&) = delete;

  // Writes the row through to the file. Throws afb::Error "cannot append to <path>: <cause>"
  // if it cannot be written (a full disk), as do the constructor and Flush.
  void Log(int64_t env_step, std::string_view metric, double value, double wall_s);
  // Flushes and fsyncs (called at checkpoints).
  void Flush();
  const std::string& path() const { return path_; }

 private:
  // Throws "cannot append to <path>: <strerror(err)>" (EIO if err is 0).
  [[noreturn]] void FailAppend(int err) const;

  std::string path_, task_, method_;
  int seed_;
  std::FILE* file_ = nullptr;
};

// Reads a progress CSV written by MetricSink; throws afb::Error naming the file and line.
std::vector<MetricRow> ReadMetrics(const std::string& path);
// Reads every progress.csv below `root` (recursively).
std::vector<MetricRow> ReadMetricsTree(const std::string& root);

// The env step of the last "<event> step=N ..." line of <run_dir>/events.log (event: "finish",
// "checkpoint", ...); -1 when there is none or no events.log. A committed run folder keeps no
// checkpoints: its last "finish step=N" is what says it finished.
int64_t LastEventStep(const std::string& run_dir, std::string_view event);

// The env step <run_dir>/checkpoint/LATEST names; 0 when there is none or it does not parse.
int64_t LatestCheckpointStep(const std::string& run_dir);

// Whether the run folder holds a finished run of `total_steps` env steps: its newest checkpoint
// is at the end, or its events.log's last finish line is (a committed folder keeps no
// checkpoints). The one rule `train`, `run`, `sweep` and `report` read.
bool RunFolderFinished(const std::string& run_dir, int64_t total_steps);

}  // namespace afb::reports
