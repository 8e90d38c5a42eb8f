#include "reports/timing.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "reports/aggregate.h"
#include "reports/report_common.h"

namespace afb::reports {
namespace {

std::string Duration(double s) {
  if (!(s >= 0)) return "—";
  if (s < 60) return fmt::format("{:.1f}s", s);
  if (s < 3600) return fmt::format("{}m{:02d}s", int(s) / 60, int(s) % 60);
  return fmt::format("{}h{:02d}m", int(s) / 3600, int(s) % 3600 / 60);
}

// Mean over a run's rows of one metric (NaN if none).
double RunMean(const ReportData& d, const RunInfo& run, const char* metric) {
  std::vector<double> v;
  for (const MetricRow& r : d.rows)
    if (r.task == run.task && r.method == run.method && r.seed == run.seed && r.metric == metric)
      v.push_back(r.value);
  return Mean(v);
}

std::string Number(double x, const char* fmt_spec) {
  return std::isfinite(x) ? fmt::format(fmt::runtime(fmt_spec), x) : std::string("—");
}

}  // namespace

std::string TimingMarkdown(const ReportData& d, const ReportOptions& o) {
  std::string md = Header(o, "timing");
  md +=
      "- wall time of a run = sum over its evaluation intervals of steps / (env steps/s), so "
      "resumed runs count only the time spent stepping; env steps/s = steps / wall time; "
      "update ms and planner µs per env step are means over the intervals\n\n";
  for (const std::string& task : Tasks(d)) {
    md += fmt::format("## {}\n\n", task) + Protocol(RunsOf(d, task)) + "\n";
    md +=
        "| method | runs | wall per run (mean, min-max) | env steps/s | update ms | planner µs "
        "per env step | planner pretraining |\n|---|---|---|---|---|---|---|\n";
    for (const std::string& method : Methods(d, task)) {
      const auto runs = RunsOf(d, task, method);
      std::vector<double> walls, sps, update, planner;
      std::string pretrain = "—";
      for (const RunInfo* r : runs) {
        walls.push_back(r->wall_s);
        if (r->wall_s > 0) sps.push_back(r->steps_done / r->wall_s);
        const double u = RunMean(d, *r, kReportUpdateMs), p = RunMean(d, *r, kReportPlannerUs);
        if (std::isfinite(u)) update.push_back(u);
        if (std::isfinite(p)) planner.push_back(p);
        if (!r->planner.empty())
          pretrain = fmt::format(
              "{} {} updates, {}", r->planner, r->planner_updates,
              r->pretrain_s >= 0 ? Duration(r->pretrain_s) : std::string("time not recorded"));
      }
      const auto [lo, hi] = std::minmax_element(walls.begin(), walls.end());
      md += fmt::format("| {} | {} | {} ({}-{}) | {} | {} | {} | {} |\n", method, runs.size(),
                        Duration(Mean(walls)), Duration(*lo), Duration(*hi),
                        Number(Mean(sps), "{:.0f}"), Number(Mean(update), "{:.2f}"),
                        Number(Mean(planner), "{:.0f}"), pretrain);
    }
    md += "\n";
  }
  md += "## Per run\n\n| task | method | seed | env steps | wall | env steps/s | folder |\n";
  md += "|---|---|---|---|---|---|---|\n";
  for (const RunInfo& r : d.runs)
    md += fmt::format("| {} | {} | {} | {} | {} | {} | `{}` |\n", r.task, r.method, r.seed,
                      r.steps_done, Duration(r.wall_s),
                      r.wall_s > 0 ? fmt::format("{:.0f}", r.steps_done / r.wall_s) : "—", r.dir);
  return md;
}

}  // namespace afb::reports
