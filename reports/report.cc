#include "reports/report.h"

#include <fmt/format.h>

#include <algorithm>

#include "core/atomic_file.h"
#include "core/error.h"
#include "reports/across_tasks.h"
#include "reports/aggregate.h"
#include "reports/claims.h"
#include "reports/plots.h"
#include "reports/report_common.h"
#include "reports/shared_runs.h"
#include "reports/summary.h"
#include "reports/timing.h"

namespace afb::reports {

std::vector<std::string> WriteReport(const ReportData& d, const ReportOptions& o) {
  if (d.runs.empty()) Fail("no run folder with metric rows to report");
  AFB_CHECK(!o.out_dir.empty(), "report output folder");
  const std::string claims = ClaimsMarkdown(d, o);  // first: a bad reason writes nothing
  MakeDirs(o.out_dir);
  std::vector<std::string> written;
  auto write = [&](const std::string& name, const std::string& text) {
    const std::string path = o.out_dir + "/" + name;
    WriteFileAtomic(path, text);
    written.push_back(path);
  };
  write("summary.md", SummaryMarkdown(d, o));
  write("timing.md", TimingMarkdown(d, o));
  write("claims.md", claims);
  for (const std::string& task : Tasks(d)) {
    const std::string metric = TaskMetric(d, task);
    std::vector<Curve> curves = Curves(RowsOf(d, task), metric);
    std::stable_sort(curves.begin(), curves.end(), [](const Curve& a, const Curve& b) {
      return MethodRank(a.method) < MethodRank(b.method);
    });
    for (Curve& c : curves)
      if (const std::string from = SharedFrom(d, task, c.method); !from.empty())
        c.legend_note = "shared: " + from;
    write(fmt::format("curves-{}.svg", task),
          CurvesSvg(curves, fmt::format("{} ({})", task, ShortProtocol(RunsOf(d, task))),
                    MetricUnit(metric)));
    // Trajectories: per method, the lowest seed that wrote them.
    std::vector<TrajectoryPanel> panels;
    std::string env;
    for (const std::string& method : Methods(d, task))
      for (const RunInfo* r : RunsOf(d, task, method)) {
        if (!r->has_trajectories) continue;
        env = r->env;
        panels.push_back({method, r->seed, ReadTrajectories(r->dir + "/trajectories.csv"),
                          r->shared_from.empty() ? "" : " shared"});
        break;
      }
    if (!panels.empty() && !env.empty())
      write(fmt::format("trajectories-{}.svg", task),
            TrajectoriesSvg(env, fmt::format("{}: evaluation paths at the end of training", task),
                            panels));
  }
  // Across tasks, when two or more tasks have a normalized score.
  const AcrossTasksView across = AcrossTasksOf(d, o);
  if (across.Shown()) {
    write("across-tasks.csv", AcrossTasksCsv(across));
    write("performance-profile.csv", PerformanceProfileCsv(across));
    write("performance-profile.svg", AcrossTasksProfileSvg(across));
  }
  return written;
}

}  // namespace afb::reports
