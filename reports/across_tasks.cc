#include "reports/across_tasks.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>
#include <utility>

#include "core/error.h"
#include "core/rng.h"
#include "reports/plots.h"
#include "reports/report_common.h"
#include "reports/shared_runs.h"

namespace afb::reports {
namespace {

std::string Interval(const Estimate& e) {
  return fmt::format("{:.1f} [{:.1f}, {:.1f}]", e.value, e.lo, e.hi);
}

// The fewest and most runs a task of any listed method holds.
std::pair<size_t, size_t> RunsPerTaskRange(const std::vector<MethodAcrossTasks>& methods) {
  size_t lo = std::numeric_limits<size_t>::max(), hi = 0;
  for (const MethodAcrossTasks& m : methods)
    for (const auto& s : m.strata) {
      lo = std::min(lo, s.size());
      hi = std::max(hi, s.size());
    }
  return {std::min(lo, hi), hi};
}

// "3", or "1-3" when the tasks hold different numbers of runs.
std::string Range(std::pair<size_t, size_t> r) {
  return r.first == r.second ? fmt::format("{}", r.first) : fmt::format("{}-{}", r.first, r.second);
}

// "a;b;c"
template <typename T, typename F>
std::string Joined(const std::vector<T>& items, F text) {
  std::string s;
  for (const T& x : items) {
    if (!s.empty()) s += ';';
    s += text(x);
  }
  return s;
}

std::vector<BesideSac> BesideSacOf(const std::vector<MethodAcrossTasks>& methods, int samples) {
  const auto sac = std::find_if(methods.begin(), methods.end(), [](const MethodAcrossTasks& m) {
    return m.method == kSharedMethod;
  });
  std::vector<BesideSac> out;
  if (sac == methods.end()) return out;
  for (const MethodAcrossTasks& m : methods) {
    if (m.method == sac->method || m.tasks == sac->tasks) continue;  // the main table compares
    BesideSac b;
    b.method = m.method;
    for (size_t i = 0; i < m.tasks.size(); ++i) {
      const auto j = std::find(sac->tasks.begin(), sac->tasks.end(), m.tasks[i]);
      if (j == sac->tasks.end()) continue;
      b.tasks.push_back(m.tasks[i]);
      b.strata.push_back(m.strata[i]);
      b.sac_strata.push_back(sac->strata[size_t(j - sac->tasks.begin())]);
    }
    if (b.tasks.size() < 2) continue;
    const std::string key = m.method + " beside " + sac->method;
    auto [iqm, boots] = StratifiedIqmResamples(b.strata, samples, SeedFor(kAcrossTasksSeed, key));
    auto [sac_iqm, sac_boots] =
        StratifiedIqmResamples(b.sac_strata, samples, SeedFor(kAcrossTasksSeed, key + " (SAC)"));
    b.iqm = {iqm, iqm, iqm};
    b.sac_iqm = {sac_iqm, sac_iqm, sac_iqm};
    b.difference = {iqm - sac_iqm, iqm - sac_iqm, iqm - sac_iqm};
    if (!boots.empty() && boots.size() == sac_boots.size()) {
      std::vector<double> diff(boots.size());
      for (size_t r = 0; r < boots.size(); ++r) diff[r] = boots[r] - sac_boots[r];
      std::tie(b.iqm.lo, b.iqm.hi) = PercentileInterval95(std::move(boots));
      std::tie(b.sac_iqm.lo, b.sac_iqm.hi) = PercentileInterval95(std::move(sac_boots));
      std::tie(b.difference.lo, b.difference.hi) = PercentileInterval95(std::move(diff));
    }
    out.push_back(std::move(b));
  }
  return out;
}

}  // namespace

std::vector<double> ProfileThresholds(const std::vector<double>& scores, int count) {
  AFB_CHECK(count >= 2, "profile thresholds: count {} must be at least 2", count);
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (double x : scores)
    if (std::isfinite(x)) {
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
  if (lo > hi) {  // no scores
    lo = 0;
    hi = 1;
  } else if (lo == hi) {
    lo -= 1;
    hi += 1;
  }
  // The ends on a round step: the first strictly below the lowest score, the last at or above the
  // highest.
  const double step = NiceStep((hi - lo) / 10);
  double first = std::floor(lo / step) * step, last = std::ceil(hi / step) * step;
  if (first >= lo) first -= step;
  if (last < hi) last += step;
  std::vector<double> taus(count);
  for (int k = 0; k < count; ++k) taus[k] = first + (last - first) * k / (count - 1);
  taus.back() = last;
  return taus;
}

AcrossTasksView AcrossTasksOf(const ReportData& d, const ReportOptions& o) {
  AcrossTasksView v;
  v.samples = o.bootstrap_samples;
  for (const std::string& task : Tasks(d))
    if (TaskMetric(d, task) == kReportEvalScore) v.tasks.push_back(task);
  if (!v.Shown()) return v;
  // Each method's final scores, one stratum per task (the per-task tables' final values).
  std::map<std::string, MethodAcrossTasks> by_method;
  std::vector<double> all;
  for (const std::string& task : v.tasks) {
    for (const RunInfo* r : RunsOf(d, task))
      if (r->shared_from.empty()) v.runs.push_back(r);
    for (const MethodSummary& m : Summaries(RowsOf(d, task), kReportEvalScore, o.last_k, 0)) {
      // Shared runs count under their own task alone.
      if (const std::string from = SharedFrom(d, task, m.method); !from.empty()) {
        v.left_out.push_back(fmt::format("{} on {} (the runs of {})", m.method, task, from));
        continue;
      }
      MethodAcrossTasks& e = by_method[m.method];
      e.method = m.method;
      e.tasks.push_back(task);
      e.strata.push_back(m.final_value.per_seed);
      all.insert(all.end(), m.final_value.per_seed.begin(), m.final_value.per_seed.end());
    }
  }
  for (auto& [name, m] : by_method) v.methods.push_back(std::move(m));
  std::stable_sort(v.methods.begin(), v.methods.end(),
                   [](const MethodAcrossTasks& a, const MethodAcrossTasks& b) {
                     return MethodRank(a.method) < MethodRank(b.method);
                   });
  // One threshold grid for every method, then each method's statistics and profile.
  v.taus = ProfileThresholds(all, kProfileThresholds);
  for (MethodAcrossTasks& m : v.methods)
    m.scores =
        StratifiedEstimates(m.strata, v.taus, v.samples, SeedFor(kAcrossTasksSeed, m.method));
  v.beside_sac = BesideSacOf(v.methods, v.samples);
  return v;
}

std::string AcrossTasksMarkdown(const AcrossTasksView& v, const ReportOptions& o) {
  if (!v.Shown()) return "";
  std::string md = "## Across tasks: final normalized score\n\n" + Protocol(v.runs) + "\n";
  md +=
      "| method | tasks | runs | runs resampled per task | IQM [95% CI] | mean [95% CI] | "
      "median [95% CI] |\n|---|---|---|---|---|---|---|\n";
  bool same_tasks = true;
  for (const MethodAcrossTasks& m : v.methods) {
    size_t runs = 0;
    for (const auto& s : m.strata) runs += s.size();
    same_tasks &= m.tasks == v.methods.front().tasks;
    md += fmt::format("| {} | {} | {} | {} | {} | {} | {} |\n", m.method, m.tasks.size(), runs,
                      Range(RunsPerTaskRange({m})), Interval(m.scores.iqm), Interval(m.scores.mean),
                      Interval(m.scores.median));
  }
  md += "\n";
  md += fmt::format(
      "- at {} runs per task these intervals are too narrow: a resample can only repeat the runs "
      "a task has, so it shows the spread of these runs, not of the runs a new seed would give\n",
      Range(RunsPerTaskRange(v.methods)));
  md += fmt::format(
      "- a run's score is its final score in the tables above (mean of its last {} evaluations), "
      "pooled over the method's tasks; IQM = mean of the middle 50% of the pooled runs (⌊n/4⌋ "
      "dropped at each end, as scipy.stats.trim_mean(x, 0.25)); mean and median of the same "
      "runs\n",
      o.last_k);
  md += fmt::format(
      "- 95% intervals: {} stratified bootstrap resamples per method (each task's runs redrawn "
      "with replacement from that task alone, as many as it has; seed {} and the method's name), "
      "the 2.5th and 97.5th percentiles of each statistic over the resamples\n",
      v.samples, kAcrossTasksSeed);
  if (!v.left_out.empty()) {
    std::string left_out;
    for (const std::string& c : v.left_out) left_out += (left_out.empty() ? "" : "; ") + c;
    md += fmt::format(
        "- each run counts once: {} does not read the dataset, so its runs of one task are shown "
        "beside the other datasets of their env, but pooled here under their own task alone, not "
        "again as {}\n",
        kSharedMethod, left_out);
  }
  if (!same_tasks)
    md += fmt::format(
        "- the methods did not all run on the same tasks: each row pools its own tasks' runs, so "
        "rows over different tasks do not compare{}\n",
        v.beside_sac.empty() ? "" : "; the table below compares on the tasks both ran");
  if (!v.beside_sac.empty()) {
    md += fmt::format(
        "\n### Beside {0} on the tasks both ran\n\n"
        "| method | tasks | runs ({0}) | IQM [95% CI] | {0} IQM [95% CI] | difference [95% CI] | "
        "verdict |\n|---|---|---|---|---|---|---|\n",
        kSharedMethod);
    for (const BesideSac& b : v.beside_sac) {
      size_t runs = 0, sac_runs = 0;
      for (const auto& s : b.strata) runs += s.size();
      for (const auto& s : b.sac_strata) sac_runs += s.size();
      const std::string verdict = b.difference.lo > 0   ? fmt::format("ahead of {}", kSharedMethod)
                                  : b.difference.hi < 0 ? fmt::format("behind {}", kSharedMethod)
                                                        : "*not resolved* (the interval holds 0)";
      std::string tasks;
      for (const std::string& t : b.tasks) tasks += (tasks.empty() ? "" : ", ") + t;
      md += fmt::format("| {} | {} | {} ({}) | {} | {} | {:+.1f} [{:+.1f}, {:+.1f}] | {} |\n",
                        b.method, tasks, runs, sac_runs, Interval(b.iqm), Interval(b.sac_iqm),
                        b.difference.value, b.difference.lo, b.difference.hi, verdict);
    }
    md += fmt::format(
        "\n- each side pools its runs of those tasks only; {} independent stratified resamples "
        "per side, the difference's interval from their IQMs taken pair by pair; the same "
        "caution on narrow intervals holds\n",
        v.samples);
  }
  md += fmt::format(
      "\n![performance profile across tasks](performance-profile.svg)\n\n"
      "Performance profile: per method, the fraction of its runs (pooled over its tasks) with a "
      "final normalized score above τ, at {} thresholds from {:g} to {:g}; the band is the 95% "
      "interval over the same resamples. Numbers: [across-tasks.csv](across-tasks.csv), "
      "[performance-profile.csv](performance-profile.csv).\n\n",
      v.taus.size(), v.taus.front(), v.taus.back());
  return md;
}

std::string AcrossTasksCsv(const AcrossTasksView& v) {
  std::string csv = "method,statistic,value,ci_low,ci_high,tasks,runs_per_task,resamples,seed\n";
  for (const MethodAcrossTasks& m : v.methods) {
    const std::string tasks = Joined(m.tasks, [](const std::string& t) { return t; });
    const std::string runs =
        Joined(m.strata, [](const std::vector<double>& s) { return std::to_string(s.size()); });
    for (const auto& [name, e] : {std::pair{"iqm", m.scores.iqm}, std::pair{"mean", m.scores.mean},
                                  std::pair{"median", m.scores.median}})
      csv += fmt::format("{},{},{:.6g},{:.6g},{:.6g},{},{},{},{}\n", m.method, name, e.value, e.lo,
                         e.hi, tasks, runs, v.samples, kAcrossTasksSeed);
  }
  return csv;
}

std::string PerformanceProfileCsv(const AcrossTasksView& v) {
  std::string csv = "method,tau,fraction,ci_low,ci_high\n";
  for (const MethodAcrossTasks& m : v.methods)
    for (const ProfilePoint& p : m.scores.profile)
      csv += fmt::format("{},{:.6g},{:.6g},{:.6g},{:.6g}\n", m.method, p.tau, p.fraction.value,
                         p.fraction.lo, p.fraction.hi);
  return csv;
}

std::string AcrossTasksProfileSvg(const AcrossTasksView& v) {
  std::vector<ProfileCurve> curves;
  for (const MethodAcrossTasks& m : v.methods) curves.push_back({m.method, m.scores.profile});
  return PerformanceProfileSvg(
      curves, fmt::format("{} tasks pooled ({})", v.tasks.size(), ShortProtocol(v.runs)),
      "final normalized score τ (D4RL ×100)");
}

}  // namespace afb::reports
