// Where a method's effect appears at the paper's budget, and the note a shorter run gives when
// it stops before that point. A quick run of antmaze-umaze (200k env steps) ends before
// AF-Guide first reaches the goal in the paper-budget study, so its 0 against SAC's 0 says
// nothing about the paper's claim; the note says so on the terminal and at the top of
// summary.md, with the step where the effect does appear and the command that shows it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "reports/report.h"

namespace afb::reports {

// The first evaluation step at which `method`'s success rate, averaged over the first `seeds`
// seeds of the study, exceeds `success` (a fraction), with the study it was measured in.
struct EffectOnset {
  const char* task;
  const char* method;
  const char* against;  // the method it is compared with in the note
  double success;
  int64_t env_step;
  int seeds;
  const char* study;    // run folders: <study>/<task>/<af-guide|...>/seed-<i>/progress.csv
  const char* command;  // the command that runs the study's cells of this task
};

// The onsets measured so far (tests/reports/budget_note_test.cc recomputes each from the
// committed study runs).
const std::vector<EffectOnset>& KnownOnsets();

// The first step at which the mean over `per_seed` curves (eval steps -> success, each sorted
// by step) exceeds `success`, counting only steps every curve has; -1 when none does.
int64_t FirstStepAbove(const std::vector<std::vector<std::pair<int64_t, double>>>& per_seed,
                       double success);

// One sentence per task whose runs stop before a known onset and whose final scores do not
// show `method` ahead of `against` (the Welch interval of the difference above 0). Empty when
// no task needs one.
std::vector<std::string> BudgetNotes(const ReportData& data, const ReportOptions& options);

}  // namespace afb::reports
