#include "reports/report_common.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdint>
#include <ctime>
#include <limits>
#include <set>

#include "core/provenance.h"

namespace afb::reports {
namespace {

std::string Join(const std::set<std::string>& values, const char* empty) {
  std::string s;
  for (const auto& v : values) s += (s.empty() ? "" : "/") + v;
  return s.empty() ? empty : s;
}

}  // namespace

std::string Steps(double n) {
  if (n >= 1e6) return fmt::format("{:g}M", n / 1e6);
  if (n >= 1e3) return fmt::format("{:g}k", n / 1e3);
  return fmt::format("{:g}", n);
}

std::string SeedList(std::vector<int> seeds) {
  std::sort(seeds.begin(), seeds.end());
  seeds.erase(std::unique(seeds.begin(), seeds.end()), seeds.end());
  if (seeds.empty()) return "none";
  if (seeds.size() > 2 && seeds.back() - seeds.front() == int(seeds.size()) - 1)
    return fmt::format("{}-{}", seeds.front(), seeds.back());
  std::string s;
  for (int x : seeds) s += fmt::format("{}{}", s.empty() ? "" : ", ", x);
  return s;
}

std::vector<const RunInfo*> RunsOf(const ReportData& d, const std::string& task,
                                   const std::string& method) {
  std::vector<const RunInfo*> out;
  for (const RunInfo& r : d.runs)
    if (r.task == task && (method.empty() || r.method == method)) out.push_back(&r);
  return out;
}

std::vector<std::string> Tasks(const ReportData& d) {
  std::set<std::string> t;
  for (const RunInfo& r : d.runs) t.insert(r.task);
  return {t.begin(), t.end()};
}
std::vector<std::string> Methods(const ReportData& d, const std::string& task) {
  std::set<std::string> m;
  for (const RunInfo& r : d.runs)
    if (r.task == task) m.insert(r.method);
  std::vector<std::string> v(m.begin(), m.end());
  std::stable_sort(v.begin(), v.end(), [](const std::string& a, const std::string& b) {
    return MethodRank(a) < MethodRank(b);
  });
  return v;
}

std::string TaskMetric(const ReportData& d, const std::string& task) {
  for (const MetricRow& r : d.rows)
    if (r.task == task && r.metric == kReportEvalScore) return kReportEvalScore;
  return kReportEvalReturn;
}
std::string MetricUnit(const std::string& metric) {
  return metric == kReportEvalScore ? "normalized score (D4RL ×100)" : "return";
}

std::vector<MetricRow> RowsOf(const ReportData& d, const std::string& task) {
  std::vector<MetricRow> out;
  for (const MetricRow& r : d.rows)
    if (r.task == task) out.push_back(r);
  return out;
}

std::string ShortProtocol(const std::vector<const RunInfo*>& runs) {
  std::set<std::string> presets;
  std::vector<int> seeds;
  int64_t hi = 0;
  for (const RunInfo* r : runs) {
    presets.insert(r->preset.empty() ? "unrecorded" : r->preset);
    seeds.push_back(r->seed);
    hi = std::max(hi, r->steps_done);
  }
  return fmt::format("preset {} · seeds {} · {} env steps", Join(presets, "unrecorded"),
                     SeedList(seeds), Steps(hi));
}

std::string Protocol(const std::vector<const RunInfo*>& runs) {
  std::set<std::string> presets, budgets, evals, commits;
  std::vector<int> seeds;
  int64_t lo = std::numeric_limits<int64_t>::max(), hi = 0;
  for (const RunInfo* r : runs) {
    presets.insert(r->preset.empty() ? "unrecorded" : r->preset);
    if (r->total_steps > 0) budgets.insert(std::to_string(r->total_steps));
    if (r->eval_every > 0)
      evals.insert(fmt::format("every {} ({} episodes)", r->eval_every, r->eval_episodes));
    if (!r->commit.empty()) commits.insert(r->commit);
    seeds.push_back(r->seed);
    lo = std::min(lo, r->steps_done);
    hi = std::max(hi, r->steps_done);
  }
  const std::string ran = runs.empty() ? "0"
                          : lo == hi   ? std::to_string(hi)
                                       : fmt::format("{}-{}", lo, hi);
  return fmt::format(
      "_preset {} · env steps run {} (budget {}) · seeds {} · eval {} · machine {} · commit {}_\n",
      Join(presets, "unrecorded"), ran, Join(budgets, "unrecorded"), SeedList(seeds),
      Join(evals, "unrecorded"), RunMachines(runs), Join(commits, "unrecorded"));
}

std::string RunMachines(const std::vector<const RunInfo*>& runs) {
  std::set<std::string> machines;
  size_t unrecorded = 0;
  for (const RunInfo* r : runs) {
    machines.insert(r->machines.begin(), r->machines.end());
    unrecorded += r->machines.empty();
  }
  if (machines.empty()) return "unrecorded";
  std::string s = Join(machines, "");
  if (unrecorded > 0)
    s += fmt::format("; {} run{} unrecorded", unrecorded, unrecorded == 1 ? "" : "s");
  return s;
}

std::vector<const RunInfo*> AllRuns(const ReportData& data) {
  std::vector<const RunInfo*> out;
  for (const RunInfo& r : data.runs)
    if (r.shared_from.empty()) out.push_back(&r);  // a shared SAC run once, in its own task
  return out;
}

const MethodSummary* FindSummary(const std::vector<MethodSummary>& v, const std::string& method) {
  for (const MethodSummary& m : v)
    if (m.method == method) return &m;
  return nullptr;
}

std::string Header(const ReportOptions& o, const std::string& what,
                   const std::vector<const RunInfo*>& runs) {
  char date[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof(date), "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  std::string s = fmt::format("# {}: {}\n\n", o.title, what);
  s += fmt::format("- generated {}{}\n", date,
                   o.command.empty() ? "" : fmt::format(" from `{}`", o.command));
  s += fmt::format("- the runs' machines: {}; this file made on {}\n", RunMachines(runs),
                   MachineDescription());
  return s;
}

}  // namespace afb::reports
