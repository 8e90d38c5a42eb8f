// Synthetic run folders for the report tests, as `afbench train` leaves them: config.json (task,
// env from the task registry, seed, budget, evaluation), checkpoint/LATEST and a progress.csv of
// evaluation rows.
#pragma once

#include <fmt/format.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "core/atomic_file.h"
#include "datasets/tasks.h"
#include "reports/metric_sink.h"

namespace afb::reports::testing {

// A fresh folder under the system's temp folder, named for the test and the process.
inline std::string FreshDir(const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path p = fs::temp_directory_path() / ("afb_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

// How many times `what` occurs in `text` (overlapping occurrences counted).
inline size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

struct FakeRun {
  std::string task, method;  // "halfcheetah-medium", "AF-Guide"
  int seed = 0;
  int64_t steps = 0, every = 0;              // evaluations at every, 2 every, ..., steps
  std::function<double(int64_t)> ret;        // eval/return at an env step
  std::function<double(int64_t)> success{};  // eval/success_rate; none when empty
};

// Writes `run` into `dir`: each evaluation's eval/return, its D4RL normalized score by the task's
// references (FindTask) and, when given, eval/success_rate.
inline void WriteRun(const std::string& dir, const FakeRun& run) {
  std::filesystem::create_directories(dir + "/checkpoint");
  const TaskSpec& spec = FindTask(run.task);
  WriteFileAtomic(dir + "/config.json",
                  fmt::format("{{\"task\": \"{}\", \"env\": \"{}\", \"seed\": {}, "
                              "\"total_steps\": {}, \"eval_every\": {}, \"eval_episodes\": 10, "
                              "\"preset\": \"paper\", \"commit\": \"abc123\"}}\n",
                              run.task, spec.env, run.seed, run.steps, run.every));
  WriteFileAtomic(dir + "/checkpoint/LATEST", std::to_string(run.steps));
  MetricSink sink(dir + "/progress.csv", run.task, run.method, run.seed, -1);
  for (int64_t step = run.every; step <= run.steps; step += run.every) {
    const double r = run.ret(step);
    sink.Log(step, "eval/return", r, 1.0);
    if (spec.scored()) sink.Log(step, "eval/normalized_score", NormalizedScore(spec, r), 1.0);
    if (run.success) sink.Log(step, "eval/success_rate", run.success(step), 1.0);
    sink.Log(step, "time/env_steps_per_s", 1000.0, 1.0);
  }
  sink.Flush();
}

// A run whose every evaluation returns `value`.
inline std::function<double(int64_t)> Flat(double value) {
  return [value](int64_t) { return value; };
}
// `before` at evaluations up to `step`, `after` beyond it.
inline std::function<double(int64_t)> StepAt(int64_t step, double before, double after) {
  return [=](int64_t s) { return s <= step ? before : after; };
}

}  // namespace afb::reports::testing
