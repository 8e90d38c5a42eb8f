#include "reports/timing.h"

#include <gtest/gtest.h>

#include <string>

#include "reports/report.h"
#include "reports/run_folders.h"

namespace afb::reports {
namespace {

// One run evaluated at 10k and 20k env steps with the given per-interval rates.
ReportData OneRun(int train_every) {
  ReportData d;
  RunInfo r;
  r.task = "antmaze-umaze";
  r.method = "AF-Guide";
  r.total_steps = r.steps_done = 20000;
  r.train_every = train_every;
  r.dir = "runs/af-guide/seed-0";
  d.runs.push_back(r);
  for (int64_t step : {10000, 20000}) {
    auto row = [&](const char* metric, double v) {
      d.rows.push_back({r.task, r.method, 0, step, metric, v, 0.0});
    };
    row(kReportEvalScore, 0);
    row(kReportStepsPerSecond, 500);  // 2000 µs per env step, evaluations included
    row(kReportEnvUs, 400);
    row(kReportUpdateMs, 5);  // per gradient step: 1000 µs per env step at one per 5
    row(kReportPlannerWaitUs, 10);
    row(kReportEvalS, 2);  // 200 µs per env step over a 10k interval
    row(kReportPlannerUs, 100);
  }
  return d;
}

TEST(TimingTest, BreakdownSplitsTheWallTimeIntoPhysicsUpdatesWaitEvaluationAndRest) {
  const std::string md = TimingMarkdown(OneRun(5), ReportOptions{});
  EXPECT_NE(md.find("| AF-Guide | 2000 µs (100%) | 400 µs (20%) | 1000 µs (50%) | 10 µs (0%) | "
                    "200 µs (10%) | 390 µs (20%) | 100 µs (5%) |"),
            std::string::npos)
      << md;
  // Without train_every in config.json the updates' time is unknown and lands in the rest.
  const std::string unknown = TimingMarkdown(OneRun(0), ReportOptions{});
  EXPECT_NE(unknown.find("| AF-Guide | 2000 µs (100%) | 400 µs (20%) | — | 10 µs (0%) | "
                         "200 µs (10%) | 1390 µs (70%) |"),
            std::string::npos)
      << unknown;
}

}  // namespace
}  // namespace afb::reports
