// afbench report DIR...: summary.md, timing.md, claims.md, curves-<task>.svg, (maze tasks)
// trajectories-<task>.svg and (two or more scored tasks) the across-task CSVs and
// performance-profile.svg from any set of run folders (reports/report.h lists what is written,
// reports/run_folders.h what is read, reports/shared_runs.h how SAC's runs serve every dataset of
// their env).
#include <fmt/format.h>

#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "reports/claims.h"
#include "reports/report.h"
#include "suite/cli/commands.h"

namespace afb::cli {
namespace {

struct ReportArgs {
  std::vector<std::string> dirs;
  std::string runs, out, title = "afbench results", command, reasons;
  int last_k = 3;
};

void RunReport(const ReportArgs& a) {
  std::vector<std::string> roots = a.dirs;
  if (!a.runs.empty()) roots.push_back(a.runs);
  if (roots.empty()) roots.push_back("runs");
  const std::vector<std::string> folders = reports::FindRunFolders(roots);
  if (folders.empty()) Fail("no run folders (folders with a progress.csv) below {}", roots[0]);
  if (a.out.empty() && roots.size() > 1)
    Fail("with several run folders, say where the report goes: --out DIR");
  reports::ReportOptions o;
  o.out_dir = a.out.empty() ? roots[0] + "/report" : a.out;
  o.title = a.title;
  o.last_k = a.last_k;
  o.command = a.command;
  if (!a.reasons.empty()) {
    o.reasons_file = a.reasons;
    o.reasons = reports::ReadClaimReasons(a.reasons);
  }
  if (o.command.empty()) {
    o.command = "afbench report";
    for (const auto& r : roots) o.command += " " + r;
  }
  const reports::ReportData data = reports::LoadRunFolders(folders);
  const std::vector<std::string> written = reports::WriteReport(data, o);
  size_t folders_read = 0;  // not counting SAC's runs shown beside other datasets of their env
  for (const reports::RunInfo& r : data.runs) folders_read += r.shared_from.empty();
  fmt::print("report of {} run folders written to {}/: ", folders_read, o.out_dir);
  for (size_t i = 0; i < written.size(); ++i)
    fmt::print("{}{}", i ? ", " : "", written[i].substr(o.out_dir.size() + 1));
  fmt::print("\n");
}

}  // namespace

void AddReportCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "report",
      "Summary, claims, timing, curves, maze paths, across-task IQM from any run folders");
  auto a = std::make_shared<ReportArgs>();
  cmd->add_option("DIR", a->dirs, "Run folders or folders holding them (searched recursively)");
  cmd->add_option("--runs", a->runs, "Another folder holding run folders (default: runs)");
  cmd->add_option("--out", a->out, "Output folder (default <DIR>/report)");
  cmd->add_option("--title", a->title, "Report title")->capture_default_str();
  cmd->add_option("--last-k", a->last_k, "Evaluations averaged for the final score")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--command", a->command, "The command line that made the runs (recorded)");
  cmd->add_option("--reasons", a->reasons,
                  "A JSON file of why rows differ from the paper, printed under their claims: "
                  "[{\"claim\": N, \"task\": ..., \"test\": ... (optional), \"kind\": "
                  "\"measured\" or \"guess\", \"reason\": ...}]");
  cmd->callback([a] { RunReport(*a); });
}

}  // namespace afb::cli
