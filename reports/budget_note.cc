#include "reports/budget_note.h"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "reports/aggregate.h"
#include "reports/report_common.h"

namespace afb::reports {
namespace {

// "530k" for whole thousands, else the number.
std::string Steps(int64_t steps) {
  if (steps % 1000 == 0) return fmt::format("{}k", steps / 1000);
  return std::to_string(steps);
}

// The per-seed values of `method`'s final score on `task`, or none.
std::vector<double> FinalPerSeed(const std::vector<MethodSummary>& sums,
                                 const std::string& method) {
  const MethodSummary* s = FindSummary(sums, method);
  return s == nullptr ? std::vector<double>{} : s->final_value.per_seed;
}

}  // namespace

const std::vector<EffectOnset>& KnownOnsets() {
  static const std::vector<EffectOnset> onsets = {
      {.task = "antmaze-umaze",
       .method = "AF-Guide",
       .against = "SAC",
       .success = 0.2,
       .env_step = 360000,
       .seeds = 5,
       .study = "reports/results/paper-budget/antmaze-umaze",
       .command = "afbench run --task antmaze-umaze --preset paper --methods sac,af-guide "
                  "--seeds 0-4"},
  };
  return onsets;
}

int64_t FirstStepAbove(const std::vector<std::vector<std::pair<int64_t, double>>>& per_seed,
                       double success) {
  if (per_seed.empty()) return -1;
  std::map<int64_t, std::pair<double, size_t>> sum;  // step -> (sum, curves with a value)
  for (const auto& curve : per_seed)
    for (const auto& [step, value] : curve) {
      sum[step].first += value;
      ++sum[step].second;
    }
  for (const auto& [step, s] : sum)
    if (s.second == per_seed.size() && s.first / static_cast<double>(per_seed.size()) > success)
      return step;
  return -1;
}

std::vector<std::string> BudgetNotes(const ReportData& data, const ReportOptions& options) {
  std::vector<std::string> notes;
  for (const EffectOnset& onset : KnownOnsets()) {
    const std::vector<const RunInfo*> runs = RunsOf(data, onset.task);
    if (runs.empty()) continue;
    int64_t budget = 0;
    for (const RunInfo* r : runs)
      budget = std::max(budget, std::max(r->total_steps, r->steps_done));
    if (budget >= onset.env_step) continue;  // long enough: the claims say what the runs show
    // the per-seed final scores alone: no bootstrap
    const std::vector<MethodSummary> sums =
        Summaries(RowsOf(data, onset.task), TaskMetric(data, onset.task), options.last_k,
                  /*bootstrap_samples=*/0);
    const DifferenceInterval d =
        WelchDifference(FinalPerSeed(sums, onset.method), FinalPerSeed(sums, onset.against));
    if (d.lo > 0) continue;  // ahead already, with an interval that excludes 0
    notes.push_back(fmt::format(
        "{}: these runs stop at {} env steps, before {}'s effect appears. In the paper-budget "
        "study ({}, mean over {} seed{}), {}'s evaluation success first exceeds {:.0f}% at {} "
        "env steps; `{}` runs that budget.",
        onset.task, Steps(budget), onset.method, onset.study, onset.seeds,
        onset.seeds == 1 ? "" : "s", onset.method, 100 * onset.success, Steps(onset.env_step),
        onset.command));
  }
  return notes;
}

}  // namespace afb::reports
