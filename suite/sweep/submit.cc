#include "suite/sweep/submit.h"

#include <fmt/format.h>

#include <cstdio>
#include <map>
#include <set>

#include "algos/online/methods.h"
#include "core/error.h"
#include "reports/report.h"
#include "suite/runner.h"
#include "suite/sweep/local.h"
#include "suite/sweep/slurm.h"
#include "suite/sweep/state.h"

namespace afb::sweep {

void Submit(Manifest m, const std::string& dir, const SubmitOptions& o) {
  // which cells: selected, not complete, not running now
  Queue queue;
  std::vector<int> selected = o.only;
  if (selected.empty())
    for (size_t i = 0; i < m.cells.size(); ++i) selected.push_back(static_cast<int>(i));
  for (int i : selected)
    if (i >= static_cast<int>(m.cells.size()))
      Fail("--cells: no cell {} (the sweep has cells 0-{})", i, m.cells.size() - 1);
  std::vector<int> to_run;
  int done = 0, running = 0;
  for (int i : selected) {
    const runner::FolderCheck check = runner::InspectRunFolder(Spec(m, dir, i));
    if (check.state == runner::FolderCheck::State::kDifferent)
      Fail("{} holds a run with {}; move it away (or pass another --out) to run this sweep",
           Spec(m, dir, i).dir, check.differs);
    const CellStatus s = StatusOf(m, dir, i, queue);
    if (s.state == "done") {
      ++done;
    } else if (s.state == "running" || s.note.rfind("queued", 0) == 0) {
      ++running;
      fmt::print("  cell {} ({}) is {} ({}); left alone\n", i, CellName(m.cells[i]), s.state,
                 s.note);
    } else {
      to_run.push_back(i);
    }
  }
  std::set<int> needed;
  for (int i : to_run)
    if (m.cells[i].pretrain >= 0) needed.insert(m.cells[i].pretrain);
  const std::vector<int> pretrain(needed.begin(), needed.end());
  fmt::print(
      "afbench sweep {}: {}, preset {}, backend {}; {} done (kept), {} running, {} to run{}\n", dir,
      CellShape(m), m.preset, o.backend, done, running, to_run.size(),
      pretrain.empty() ? "" : fmt::format(" after {} pretraining job(s)", pretrain.size()));
  for (const SweepCell& c : m.cells)
    if (online::FindMethod(c.method).planner == online::PlannerKind::kTrajectory) {
      fmt::print("  AF-Guide[TT] search: {}\n", m.tt_search.Describe());
      break;
    }
  std::fflush(stdout);
  if (to_run.empty()) {
    if (!o.dry_run && running == 0) WriteSweepReport(m, dir);
    return;
  }
  if (o.backend == "local") {
    RunLocal(m, dir, to_run, pretrain, o);
  } else {
    SubmitSlurm(m, dir, to_run, pretrain, o);
    if (o.wait) {
      std::map<std::string, int> counts;
      PrintStatusTable(m, dir, &counts);
      const int not_done = static_cast<int>(m.cells.size()) - counts["done"];
      if (not_done > 0)
        Fail("{} of {} cells are not done; `afbench sweep resubmit {}` runs them", not_done,
             m.cells.size(), dir);
    }
  }
}

void WriteSweepReport(const Manifest& m, const std::string& dir) {
  const std::vector<std::string> folders = reports::FindRunFolders({dir});
  if (folders.empty()) {
    fmt::print("report: no run folders with results yet\n");
    return;
  }
  reports::ReportOptions o;
  o.out_dir = dir + "/report";
  o.title = "afbench sweep " + m.name;
  o.command = m.command;
  const reports::ReportData data = reports::LoadRunFolders(folders);
  reports::WriteReport(data, o);
  fmt::print("report of {} run folders: {}/summary.md, timing.md\n", data.runs.size(), o.out_dir);
}

std::vector<std::string> ReportArgv(const Manifest& m, const std::string& dir,
                                    const std::string& self) {
  return {
      self,        "report", dir, "--out", dir + "/report", "--title", "afbench sweep " + m.name,
      "--command", m.command};
}

}  // namespace afb::sweep
