// afbench report --runs DIR: Markdown summary, SVG learning curves and a timing table from the
// progress.csv files of any set of run folders (MetricSink rows alone; nothing else is read,
// except each run's config.json for the protocol line).
#include <fmt/format.h>
#include <unistd.h>

#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>

#include "reports/aggregate.h"
#include "reports/metric_sink.h"
#include "suite/cli/commands.h"
#include "suite/core/atomic_file.h"
#include "suite/core/error.h"

namespace afb::cli {
namespace {

struct ReportArgs {
  std::string runs = "runs", out, title = "afbench results", command;
  int last_k = 3;
};

// "Intel(R) Xeon(R) ... (2 cores)".
std::string MachineLine() {
  std::ifstream f("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return fmt::format("{} ({} cores)", model, sysconf(_SC_NPROCESSORS_ONLN));
}

// Protocol of the runs from their config.json files: distinct values per key.
std::string ProtocolLine(const std::string& root) {
  std::map<std::string, std::set<std::string>> values;
  for (auto it = std::filesystem::recursive_directory_iterator(root);
       it != std::filesystem::recursive_directory_iterator(); ++it) {
    if (it->path().filename() != "config.json") continue;
    const auto j = nlohmann::json::parse(ReadFile(it->path().string()), nullptr, false);
    if (j.is_discarded()) continue;
    for (const char* k : {"preset", "total_steps", "train_every", "eval_every", "eval_episodes",
                          "num_envs", "batch_size"})
      if (j.contains(k)) values[k].insert(j[k].dump());
  }
  std::string s;
  for (const auto& [k, v] : values) {
    std::string joined;
    for (const auto& x : v) joined += (joined.empty() ? "" : "/") + x;
    s += fmt::format("{}{} {}", s.empty() ? "" : ", ", k, joined);
  }
  return s.empty() ? "unknown (no config.json found)" : s;
}

void RunReport(const ReportArgs& a) {
  const std::vector<reports::MetricRow> rows = reports::ReadMetricsTree(a.runs);
  if (rows.empty()) Fail("no progress.csv rows below {}", a.runs);
  const std::string out = a.out.empty() ? a.runs + "/report" : a.out;
  MakeDirs(out);

  // Score if the runs logged one, else the raw return.
  bool has_score = false;
  for (const auto& r : rows) has_score |= r.metric == "eval/normalized_score";
  const std::string metric = has_score ? "eval/normalized_score" : "eval/return";
  const std::string unit = has_score ? "D4RL score ×100" : "return";

  char date[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof(date), "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  std::string md = fmt::format("# {}\n\n", a.title);
  md += fmt::format("- generated {} by `{}`\n", date,
                    a.command.empty() ? "afbench report --runs " + a.runs : a.command);
  md += fmt::format("- machine: {}\n- protocol: {}\n", MachineLine(), ProtocolLine(a.runs));
  md += fmt::format(
      "- final score per seed: mean of its last {} evaluations; IQM over seeds "
      "with a 95% percentile-bootstrap interval\n\n",
      a.last_k);
  md += "## Final scores\n\n" +
        reports::FinalScoresMarkdown(reports::FinalScores(rows, metric, a.last_k), unit) + "\n";
  if (has_score)  // the raw returns too, as papers quote both
    md += "## Final returns\n\n" +
          reports::FinalScoresMarkdown(reports::FinalScores(rows, "eval/return", a.last_k),
                                       "return") +
          "\n";

  // One SVG per task.
  std::set<std::string> tasks;
  for (const auto& r : rows) tasks.insert(r.task);
  md += "## Learning curves (mean ± std over seeds)\n\n";
  for (const std::string& task : tasks) {
    std::vector<reports::MetricRow> sub;
    for (const auto& r : rows)
      if (r.task == task) sub.push_back(r);
    const std::string file = fmt::format("curves-{}.svg", task);
    WriteFileAtomic(out + "/" + file, reports::CurvesSvg(reports::Curves(sub, metric), task, unit));
    md += fmt::format("![{}]({})\n\n", task, file);
  }

  // Timing: env steps per second over the whole run, per (task, method).
  md += "## Timing (env steps per second, mean over evaluation intervals and seeds)\n\n";
  md += "| task | method | env steps/s |\n|---|---|---|\n";
  for (const auto& c : reports::Curves(rows, "time/env_steps_per_s")) {
    double s = 0;
    for (const auto& p : c.points) s += p.mean;
    md += fmt::format("| {} | {} | {:.0f} |\n", c.task, c.method,
                      c.points.empty() ? 0.0 : s / c.points.size());
  }
  WriteFileAtomic(out + "/summary.md", md);
  fmt::print("wrote {}/summary.md and {} curve plot(s)\n", out, tasks.size());
}

}  // namespace

void AddReportCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("report", "Summary, curves and timing from run folders");
  auto a = std::make_shared<ReportArgs>();
  cmd->add_option("--runs", a->runs, "Folder holding run folders (searched recursively)")
      ->capture_default_str();
  cmd->add_option("--out", a->out, "Output folder (default <runs>/report)");
  cmd->add_option("--title", a->title, "Report title")->capture_default_str();
  cmd->add_option("--last-k", a->last_k, "Evaluations averaged for the final score")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--command", a->command, "The command line that made the runs (recorded)");
  cmd->callback([a] { RunReport(*a); });
}

}  // namespace afb::cli
