#include "reports/shared_runs.h"

#include <fmt/format.h>

#include <map>
#include <set>

namespace afb::reports {
namespace {

// What the report knows of one task of its runs.
struct TaskFacts {
  TaskSpec spec;
  bool known = false;  // spec found in the registry
  std::set<std::string> methods;
  int sac_runs = 0;
};

bool SameReferences(const TaskSpec& a, const TaskSpec& b) {
  if (!a.scored() || !b.scored()) return a.scored() == b.scored();
  return a.ref_min == b.ref_min && a.ref_max == b.ref_max;
}

}  // namespace

TaskSpec SpecOf(const std::string& task, const std::string& env, bool* found) {
  *found = true;
  for (const TaskSpec& t : AllTasks())
    if (t.name == task || t.d4rl_id == task) return t;
  for (const std::string& name : {task, env})
    for (const TaskSpec& t : AllTasks())
      if (!name.empty() && t.env == name) return EnvTask(name);
  *found = false;
  return {};
}

void Rescore(std::vector<MetricRow>& rows, const TaskSpec& to) {
  std::vector<MetricRow> out;
  out.reserve(rows.size());
  for (MetricRow& r : rows) {
    if (r.metric == kReportEvalScore) continue;
    if (r.metric == kReportEvalReturn && to.scored()) {
      MetricRow score = r;
      score.metric = kReportEvalScore;
      score.value = NormalizedScore(to, r.value);
      out.push_back(std::move(r));
      out.push_back(std::move(score));
      continue;
    }
    out.push_back(std::move(r));
  }
  rows = std::move(out);
}

void ShareSacRuns(ReportData& d) {
  // Each task's env, methods and SAC runs.
  std::map<std::string, TaskFacts> tasks;  // name order
  for (const RunInfo& r : d.runs) {
    TaskFacts& f = tasks[r.task];
    if (!f.known) f.spec = SpecOf(r.task, r.env, &f.known);
    f.methods.insert(r.method);
    if (r.method == kSharedMethod) ++f.sac_runs;
  }
  std::vector<RunInfo> runs;
  std::vector<MetricRow> rows;
  for (const auto& [task, f] : tasks) {
    if (!f.known || f.sac_runs > 0) continue;  // no env to share on, or SAC runs of its own
    // The task of the same env with the most SAC runs (the first in name order among equals).
    const std::string* from = nullptr;
    int most = 0;
    for (const auto& [other, g] : tasks)
      if (g.known && g.spec.env == f.spec.env && g.sac_runs > most) {
        from = &other;
        most = g.sac_runs;
      }
    if (from == nullptr) continue;
    for (const RunInfo& r : d.runs)
      if (r.task == *from && r.method == kSharedMethod) {
        RunInfo copy = r;
        copy.task = task;
        copy.shared_from = *from;
        runs.push_back(std::move(copy));
      }
    std::vector<MetricRow> copied;
    for (const MetricRow& r : d.rows)
      if (r.task == *from && r.method == kSharedMethod) {
        copied.push_back(r);
        copied.back().task = task;
      }
    if (!SameReferences(tasks.at(*from).spec, f.spec)) Rescore(copied, f.spec);
    rows.insert(rows.end(), copied.begin(), copied.end());
  }
  d.runs.insert(d.runs.end(), runs.begin(), runs.end());
  d.rows.insert(d.rows.end(), rows.begin(), rows.end());
}

std::string SharedFrom(const ReportData& d, const std::string& task, const std::string& method) {
  for (const RunInfo& r : d.runs)
    if (r.task == task && r.method == method && !r.shared_from.empty()) return r.shared_from;
  return "";
}

std::string SharedNote(const ReportData& d, const std::string& task) {
  std::set<std::pair<std::string, std::string>> shared;  // (method, from)
  std::string env;
  for (const RunInfo& r : d.runs)
    if (r.task == task && !r.shared_from.empty()) {
      shared.insert({r.method, r.shared_from});
      env = r.env;
    }
  bool known = false;
  const bool scored = !shared.empty() && SpecOf(task, env, &known).scored() && known;
  std::string s;
  for (const auto& [method, from] : shared)
    s += fmt::format("- {}: the runs of {}; {} does not read the dataset{}\n", method, from, method,
                     scored ? fmt::format(" (scored with {}'s D4RL references)", task) : "");
  return s;
}

}  // namespace afb::reports
