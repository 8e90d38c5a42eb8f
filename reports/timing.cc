#include "reports/timing.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "reports/aggregate.h"
#include "reports/report_common.h"
#include "reports/shared_runs.h"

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

// Where one run's wall time went, in seconds, from its progress rows: each evaluation interval's
// steps at its rates (physics and planner per env step, update per gradient step, one
// evaluation per row).
struct Breakdown {
  double wall = 0, physics = 0, updates = 0, planner_wait = 0, eval = 0, planner_thread = 0;
  int64_t steps = 0;
  Breakdown& operator+=(const Breakdown& o) {
    wall += o.wall, physics += o.physics, updates += o.updates, planner_wait += o.planner_wait;
    eval += o.eval, planner_thread += o.planner_thread, steps += o.steps;
    return *this;
  }
};
// `rows`: those of the run's task (RowsOf).
Breakdown RunBreakdown(const std::vector<MetricRow>& rows, const RunInfo& run) {
  struct Interval {
    double sps = NAN, env_us = NAN, update_ms = NAN, planner_us = NAN, wait_us = NAN, eval_s = NAN;
  };
  std::map<int64_t, Interval> at;  // env step of the evaluation -> the interval before it
  for (const MetricRow& r : rows) {
    if (r.method != run.method || r.seed != run.seed) continue;
    Interval& i = at[r.env_step];
    if (r.metric == kReportStepsPerSecond) i.sps = r.value;
    if (r.metric == kReportEnvUs) i.env_us = r.value;
    if (r.metric == kReportUpdateMs) i.update_ms = r.value;
    if (r.metric == kReportPlannerUs) i.planner_us = r.value;
    if (r.metric == kReportPlannerWaitUs) i.wait_us = r.value;
    if (r.metric == kReportEvalS) i.eval_s = r.value;
  }
  Breakdown b;
  int64_t last = 0;
  auto add = [](double* sum, double x) {
    if (std::isfinite(x)) *sum += x;
  };
  if (run.train_every <= 0) b.updates = NAN;  // unknown: config.json does not say
  for (const auto& [step, i] : at) {
    if (!(i.sps > 0)) continue;  // not an evaluation row
    const auto n = static_cast<double>(step - last);
    last = step;
    b.steps += static_cast<int64_t>(n);
    b.wall += n / i.sps;
    add(&b.physics, n * i.env_us * 1e-6);
    if (run.train_every > 0) add(&b.updates, n / run.train_every * i.update_ms * 1e-3);

    add(&b.planner_wait, n * i.wait_us * 1e-6);
    add(&b.eval, i.eval_s);
    add(&b.planner_thread, n * i.planner_us * 1e-6);
  }
  return b;
}

// "12.3 µs (45%)"
std::string Share(double part_s, const Breakdown& b) {
  if (b.steps == 0 || !(b.wall > 0) || !std::isfinite(part_s)) return "—";
  return fmt::format("{:.0f} µs ({:.0f}%)", part_s / b.steps * 1e6, 100 * part_s / b.wall);
}

// Per method, the mean over its runs of where the time per env step went.
std::string BreakdownTable(const ReportData& d, const std::string& task) {
  std::string md =
      "Where the time goes, per env step (mean over runs; share of the wall time): physics is "
      "the env's step, updates the gradient steps (one per `train_every` env steps), planner "
      "wait the time the loop waited for the planner's thread, evaluation the evaluation "
      "episodes, rest everything else (action sampling, replay buffer, bookkeeping). The "
      "planner's own thread runs beside the loop, so its time is not part of the sum.\n\n"
      "| method | wall | physics | updates | planner wait | evaluation | rest | planner thread |\n"
      "|---|---|---|---|---|---|---|---|\n";
  bool any = false;
  const std::vector<MetricRow> rows = RowsOf(d, task);
  for (const std::string& method : Methods(d, task)) {
    if (!SharedFrom(d, task, method).empty()) continue;  // timed under the task they ran on
    Breakdown all;  // summed over the runs; Share divides by their steps
    for (const RunInfo* r : RunsOf(d, task, method)) all += RunBreakdown(rows, *r);
    if (all.steps == 0) continue;
    any = true;
    const double updates = std::isfinite(all.updates) ? all.updates : 0;  // NaN: unknown
    const double rest = all.wall - all.physics - updates - all.planner_wait - all.eval;
    md += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", method, Share(all.wall, all),
                      Share(all.physics, all), Share(all.updates, all),
                      Share(all.planner_wait, all), Share(all.eval, all), Share(rest, all),
                      all.planner_thread > 0 ? Share(all.planner_thread, all) : "—");
  }
  return any ? md + "\n" : "";
}

}  // namespace

std::string TimingMarkdown(const ReportData& d, const ReportOptions& o) {
  std::string md = Header(o, "timing", AllRuns(d));
  md +=
      "- wall time of a run = sum over its evaluation intervals of steps / (env steps/s), so "
      "resumed runs count only the time spent stepping; env steps/s = steps / wall time; "
      "update ms and planner µs per env step are means over the intervals\n\n";
  for (const std::string& task : Tasks(d)) {
    // Each run once: runs shared with another dataset of their env are timed under their own.
    std::vector<const RunInfo*> own;
    for (const RunInfo* r : RunsOf(d, task))
      if (r->shared_from.empty()) own.push_back(r);
    md += fmt::format("## {}\n\n", task) + Protocol(own) + "\n";
    md +=
        "| method | runs | wall per run (mean, min-max) | env steps/s | update ms | planner µs "
        "per env step | planner pretraining |\n|---|---|---|---|---|---|---|\n";
    std::string shared;
    for (const std::string& method : Methods(d, task)) {
      if (const std::string from = SharedFrom(d, task, method); !from.empty()) {
        shared += fmt::format("- {}: the runs of {}, timed there\n", method, from);
        continue;
      }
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
              r->pretrain_s < 0 ? std::string("time not recorded")
              : r->pretrain_timed_from > 0
                  ? fmt::format("{} for updates {}-{} (it resumed a stopped pretraining)",
                                Duration(r->pretrain_s), r->pretrain_timed_from, r->planner_updates)
                  : Duration(r->pretrain_s));
      }
      const auto [lo, hi] = std::minmax_element(walls.begin(), walls.end());
      md += fmt::format("| {} | {} | {} ({}-{}) | {} | {} | {} | {} |\n", method, runs.size(),
                        Duration(Mean(walls)), Duration(*lo), Duration(*hi),
                        Number(Mean(sps), "{:.0f}"), Number(Mean(update), "{:.2f}"),
                        Number(Mean(planner), "{:.0f}"), pretrain);
    }
    md += "\n" + shared + (shared.empty() ? "" : "\n");
    md += BreakdownTable(d, task);
  }
  md += "## Per run\n\n| task | method | seed | env steps | wall | env steps/s | folder |\n";
  md += "|---|---|---|---|---|---|---|\n";
  for (const RunInfo& r : d.runs)
    if (r.shared_from.empty())
      md += fmt::format("| {} | {} | {} | {} | {} | {} | `{}` |\n", r.task, r.method, r.seed,
                        r.steps_done, Duration(r.wall_s),
                        r.wall_s > 0 ? fmt::format("{:.0f}", r.steps_done / r.wall_s) : "—", r.dir);
  return md;
}

}  // namespace afb::reports
