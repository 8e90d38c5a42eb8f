#include "reports/claims.h"

#include <fmt/format.h>

#include <cmath>
#include <string>
#include <vector>

#include "reports/aggregate.h"
#include "reports/report_common.h"

namespace afb::reports {
namespace {

enum class ClaimMetric { kAuc, kFinal, kSuccess };
enum class ClaimRelation { kBetter, kSimilar };  // `first` better than / similar to `second`

struct Claim {
  const char* quote;  // the paper's words (af-guide.tex)
  const char* first;
  const char* second;
  ClaimRelation relation;
  ClaimMetric metric;
  std::vector<const char*> tasks;  // task-name prefixes the claim covers
};

const std::vector<Claim>& PaperClaims() {
  static const std::vector<Claim> claims = {
      {"AF-Guide outperforms SAC in all evaluated locomotion and ball maze environments in "
       "terms of learning speed",
       "AF-Guide",
       "SAC",
       ClaimRelation::kBetter,
       ClaimMetric::kAuc,
       {"halfcheetah", "hopper", "walker2d", "maze2d"}},
      {"SAC struggles to complete Antmaze-Umaze, AF-Guide solves it (80% success rate with the "
       "Antmaze-Umaze dataset, 60% with Antmaze-Umaze-Diverse, at 1M steps)",
       "AF-Guide",
       "SAC",
       ClaimRelation::kBetter,
       ClaimMetric::kSuccess,
       {"antmaze-umaze"}},
      {"AF-Guide[SAC] (r_g added to the env reward) does not work in Halfcheetah and Walker2d: "
       "worse than AF-Guide",
       "AF-Guide",
       "AF-Guide[SAC]",
       ClaimRelation::kBetter,
       ClaimMetric::kFinal,
       {"halfcheetah", "walker2d"}},
      {"AF-Guide[SAC] performs similarly to SAC in Maze2d-Medium",
       "AF-Guide[SAC]",
       "SAC",
       ClaimRelation::kSimilar,
       ClaimMetric::kFinal,
       {"maze2d-medium"}},
      {"AF-Guide[Imi] performs worse than AF-Guide in Walker2d and Maze2d-Large (medium-replay "
       "data for Walker2d)",
       "AF-Guide",
       "AF-Guide[Imi]",
       ClaimRelation::kBetter,
       ClaimMetric::kFinal,
       {"walker2d", "maze2d-large"}},
      {"AF-Guide[Imi] is close to AF-Guide in Halfcheetah (medium-replay data)",
       "AF-Guide[Imi]",
       "AF-Guide",
       ClaimRelation::kSimilar,
       ClaimMetric::kFinal,
       {"halfcheetah"}},
      {"AF-Guide[TT] performs worse than AF-Guide in Halfcheetah",
       "AF-Guide",
       "AF-Guide[TT]",
       ClaimRelation::kBetter,
       ClaimMetric::kFinal,
       {"halfcheetah"}},
      {"AF-Guide[TT] has a clear advantage over AF-Guide in Hopper and Walker2d",
       "AF-Guide[TT]",
       "AF-Guide",
       ClaimRelation::kBetter,
       ClaimMetric::kFinal,
       {"hopper", "walker2d"}},
  };
  return claims;
}

// "similar": the difference of means within this fraction of the second method's mean.
constexpr double kSimilarMargin = 0.10;

bool CoversTask(const Claim& c, const std::string& task) {
  for (const char* prefix : c.tasks)
    if (task.rfind(prefix, 0) == 0) return true;
  return false;
}

}  // namespace

std::string ClaimsMarkdown(const ReportData& d, const ReportOptions& o) {
  std::string md = Header(o, "the paper's claims against these runs");
  md += fmt::format(
      "- each row compares two methods on one task by the difference of their means over seeds, "
      "with a 95% Welch t interval (unequal variances, Welch-Satterthwaite degrees of freedom), "
      "which stays honest at the 3 to 5 seeds a study has\n"
      "- learning speed = AUC (time-averaged score over the run); final = mean of each seed's "
      "last {} evaluations; success = final success rate\n"
      "- verdict for \"better\": **supported** when the interval lies above 0, **contradicted** "
      "when below, otherwise *not resolved at n seeds* with the sign of the mean difference; "
      "for \"similar\" (within ±{:.0f}% of the second method's mean): **supported** when the "
      "whole interval lies inside that margin, **contradicted** when it excludes 0 and leaves "
      "the margin, otherwise *not resolved at n seeds*; an interval that contains 0 never "
      "supports a claim\n"
      "- the runs use afbench's own datasets and budgets (see each row's protocol), not the "
      "paper's 1M steps and 4 seeds unless stated\n\n",
      o.last_k, 100 * kSimilarMargin);
  const std::vector<std::string> tasks = Tasks(d);
  int index = 0;
  for (const Claim& c : PaperClaims()) {
    ++index;
    md += fmt::format("## Claim {}: {}\n\n", index, c.quote);
    std::string rows;
    int supported = 0, contradicted = 0, unresolved = 0;
    for (const std::string& task : tasks) {
      if (!CoversTask(c, task)) continue;
      const std::vector<MetricRow> task_rows = RowsOf(d, task);
      const std::string m =
          c.metric == ClaimMetric::kSuccess ? kReportEvalSuccess : TaskMetric(d, task);
      const std::vector<MethodSummary> sums = Summaries(task_rows, m, o.last_k, 0);
      const MethodSummary* a = FindSummary(sums, c.first);
      const MethodSummary* b = FindSummary(sums, c.second);
      if (a == nullptr || b == nullptr) continue;
      const SeedStat& sa = c.metric == ClaimMetric::kAuc ? a->auc : a->final_value;
      const SeedStat& sb = c.metric == ClaimMetric::kAuc ? b->auc : b->final_value;
      const DifferenceInterval diff = WelchDifference(sa.per_seed, sb.per_seed);
      const std::string at_n = fmt::format("at {} + {} seeds", a->seeds.size(), b->seeds.size());
      std::string verdict;
      if (a->seeds.size() < 2 || b->seeds.size() < 2) {
        verdict = "*not resolved* (needs 2 or more seeds of each method)";
        ++unresolved;
      } else if (c.relation == ClaimRelation::kBetter) {
        if (diff.lo > 0) {
          verdict = "**supported**";
          ++supported;
        } else if (diff.hi < 0) {
          verdict = "**contradicted**";
          ++contradicted;
        } else {
          verdict = diff.diff == 0 ? fmt::format("*not resolved {}* (no difference)", at_n)
                                   : fmt::format("*not resolved {}* (mean difference {})", at_n,
                                                 diff.diff > 0 ? "in the claimed direction"
                                                               : "against the claim");
          ++unresolved;
        }
      } else {
        const double margin = kSimilarMargin * std::abs(sb.mean);
        if (diff.lo >= -margin && diff.hi <= margin) {
          verdict = fmt::format("**supported** (within ±{:.{}f})", margin,
                                c.metric == ClaimMetric::kSuccess ? 2 : 1);
          ++supported;
        } else if (diff.lo > 0 || diff.hi < 0) {
          verdict = fmt::format("**contradicted** ({} is {})", c.first,
                                diff.diff > 0 ? "better" : "worse");
          ++contradicted;
        } else {
          verdict = fmt::format("*not resolved {}*", at_n);
          ++unresolved;
        }
      }
      const char* quantity = m == kReportEvalScore ? "score" : "return";
      const std::string what = c.metric == ClaimMetric::kSuccess ? "success rate"
                               : c.metric == ClaimMetric::kAuc ? fmt::format("AUC of {}", quantity)
                                                               : fmt::format("final {}", quantity);
      const int digits = c.metric == ClaimMetric::kSuccess ? 2 : 1;
      rows += fmt::format(
          "| {} | {} | {:.{}f} ± {:.{}f} ({}) | {:.{}f} ± {:.{}f} ({}) | {:+.{}f} "
          "[{:+.{}f}, {:+.{}f}] | {} | {} |\n",
          task, what, sa.mean, digits, sa.std, digits, a->seeds.size(), sb.mean, digits, sb.std,
          digits, b->seeds.size(), diff.diff, digits, diff.lo, digits, diff.hi, digits, verdict,
          ShortProtocol(RunsOf(d, task)));
    }
    if (rows.empty()) {
      md += "Not tested here: no task it covers has runs of both methods.\n\n";
      continue;
    }
    md += fmt::format(
        "| task | metric | {} mean ± std (seeds) | {} mean ± std (seeds) | "
        "difference [95% t interval] | verdict | protocol |\n",
        c.first, c.second);
    md += "|---|---|---|---|---|---|---|\n" + rows + "\n";
    md += fmt::format("{} of {} task(s) support it, {} contradicted, {} not resolved.\n\n",
                      supported, supported + contradicted + unresolved, contradicted, unresolved);
  }
  return md;
}

}  // namespace afb::reports
