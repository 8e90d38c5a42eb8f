#include "reports/summary.h"

#include <fmt/format.h>

#include <algorithm>
#include <string>
#include <vector>

#include "reports/across_tasks.h"
#include "reports/aggregate.h"
#include "reports/budget_note.h"
#include "reports/report_common.h"
#include "reports/shared_runs.h"

namespace afb::reports {
namespace {

// The paper's ablation views: AF-Guide against each variant, and what the variant changes.
struct Ablation {
  const char* other;
  const char* differs;
};
const Ablation kAblations[] = {
    {"SAC", "no guidance (plain SAC)"},
    {"AF-Guide[SAC]", "r_g summed into the env reward instead of its own critic Q_g"},
    {"AF-Guide[Imi]", "planner without returns-to-go (AF-Imitation)"},
    {"AF-Guide[TT]", "trajectory-transformer planner (AFTT) instead of AFDT"},
};

std::string Stat(const SeedStat& s) { return fmt::format("{:.1f} ± {:.1f}", s.mean, s.std); }
std::string Iqm(const SeedStat& s) {
  return fmt::format("{:.1f} [{:.1f}, {:.1f}]", s.iqm, s.iqm_lo, s.iqm_hi);
}

}  // namespace

std::string SummaryMarkdown(const ReportData& d, const ReportOptions& o) {
  std::string md = Header(o, "summary", AllRuns(d));
  for (const std::string& note : BudgetNotes(d, o)) md += "\n**Budget.** " + note + "\n\n";
  md += fmt::format(
      "- final = mean of each seed's last {} evaluations; best = each seed's best evaluation; "
      "AUC = area under the learning curve divided by its step span (the time-averaged score); "
      "each as mean ± std over seeds and as the interquartile mean with a 95% stratified "
      "percentile-bootstrap interval ({} resamples)\n",
      o.last_k, o.bootstrap_samples);
  md += "- computed from the run folders' progress.csv rows alone\n\n";
  if (!d.diverged.empty()) {
    md += fmt::format(
        "**{} run(s) diverged and are not scored** (their folders hold "
        "failed.json):\n\n",
        d.diverged.size());
    for (const std::string& line : d.diverged) md += "- " + line + "\n";
    md += "\n";
  }

  for (const std::string& task : Tasks(d)) {
    const std::string metric = TaskMetric(d, task);
    const std::vector<MetricRow> rows = RowsOf(d, task);
    std::vector<MethodSummary> sums = Summaries(rows, metric, o.last_k, o.bootstrap_samples);
    std::stable_sort(sums.begin(), sums.end(), [](const MethodSummary& a, const MethodSummary& b) {
      return MethodRank(a.method) < MethodRank(b.method);
    });
    std::vector<MethodSummary> success =
        Summaries(rows, kReportEvalSuccess, o.last_k, o.bootstrap_samples);

    md += fmt::format("## {}: {}\n\n", task, MetricUnit(metric));
    md += Protocol(RunsOf(d, task)) + "\n";
    md += fmt::format(
        "| method | seeds | env steps | final mean ± std | final IQM [95% CI] | best mean ± std | "
        "best IQM [95% CI] | AUC mean ± std | AUC IQM [95% CI] |{}\n",
        success.empty() ? "" : " final success rate |");
    md += fmt::format("|---|---|---|---|---|---|---|---|---|{}\n", success.empty() ? "" : "---|");
    for (const MethodSummary& m : sums) {
      std::string succ;
      if (!success.empty()) {
        const MethodSummary* s = FindSummary(success, m.method);
        succ =
            s ? fmt::format(" {:.2f} ± {:.2f} |", s->final_value.mean, s->final_value.std) : " — |";
      }
      const bool shared = !SharedFrom(d, task, m.method).empty();
      md += fmt::format("| {}{} | {} ({}) | {} | {} | {} | {} | {} | {} | {} |{}\n", m.method,
                        shared ? " (shared)" : "", m.seeds.size(), SeedList(m.seeds), m.env_step,
                        Stat(m.final_value), Iqm(m.final_value), Stat(m.best), Iqm(m.best),
                        Stat(m.auc), Iqm(m.auc), succ);
    }
    md += "\n";
    const std::string shared_note = SharedNote(d, task);
    if (!shared_note.empty()) md += shared_note + "\n";

    // The paper's ablation views, where both sides ran.
    const MethodSummary* guide = FindSummary(sums, "AF-Guide");
    std::string ablation;
    for (const Ablation& a : kAblations) {
      const MethodSummary* other = FindSummary(sums, a.other);
      if (guide == nullptr || other == nullptr) continue;
      ablation += fmt::format(
          "| AF-Guide vs {}{} | {} | {:.1f} vs {:.1f} ({:+.1f}) | {:.1f} vs {:.1f} ({:+.1f}) | "
          "{:.1f} vs {:.1f} ({:+.1f}) |\n",
          a.other, SharedFrom(d, task, a.other).empty() ? "" : " (shared)", a.differs,
          guide->final_value.mean, other->final_value.mean,
          guide->final_value.mean - other->final_value.mean, guide->final_value.iqm,
          other->final_value.iqm, guide->final_value.iqm - other->final_value.iqm, guide->auc.mean,
          other->auc.mean, guide->auc.mean - other->auc.mean);
    }
    if (!ablation.empty()) {
      md += fmt::format("### {}: ablation views (AF-Guide against each variant)\n\n", task);
      md += Protocol(RunsOf(d, task)) + "\n";
      md +=
          "| comparison | the variant changes | final mean | final IQM | AUC mean |\n"
          "|---|---|---|---|---|\n" +
          ablation + "\n";
    }
    md += fmt::format("![{} learning curves](curves-{}.svg)\n\n", task, task);
    bool trajectories = false;
    for (const RunInfo* r : RunsOf(d, task)) trajectories |= r->has_trajectories;
    if (trajectories)
      md += fmt::format("![{} evaluation paths](trajectories-{}.svg)\n\n", task, task);
  }

  // Across tasks: the final normalized score's IQM, mean, median and profile (scored tasks only).
  md += AcrossTasksMarkdown(AcrossTasksOf(d, o), o);

  // Every run folder once (not the copies shown beside other datasets), so a partial set is
  // visible as such.
  md += "## Run folders\n\n" + Protocol([&] {
          std::vector<const RunInfo*> v;
          for (const RunInfo& r : d.runs)
            if (r.shared_from.empty()) v.push_back(&r);
          return v;
        }()) +
        "\n";
  md += "| task | method | seed | env steps | budget | finished | folder |\n";
  md += "|---|---|---|---|---|---|---|\n";
  for (const RunInfo& r : d.runs)
    if (r.shared_from.empty())
      md += fmt::format("| {} | {} | {} | {} | {} | {} | `{}` |\n", r.task, r.method, r.seed,
                        r.steps_done, r.total_steps > 0 ? std::to_string(r.total_steps) : "?",
                        r.finished ? "yes" : "no", r.dir);
  return md;
}

}  // namespace afb::reports
