#include "reports/budget_note.h"

#include <gtest/gtest.h>

#include <cctype>
#include <string>
#include <utility>
#include <vector>

#include "reports/report.h"
#include "reports/run_folders.h"

namespace afb::reports {
namespace {

using Curve = std::vector<std::pair<int64_t, double>>;

// Runs of one task: each method's seeds evaluated every 10k steps up to `steps`, scoring
// `score(method, seed)` at every evaluation (normalized score and success as antmaze logs them).
ReportData Runs(const std::string& task, int64_t steps,
                const std::vector<std::pair<std::string, std::vector<double>>>& methods) {
  ReportData d;
  for (const auto& [method, scores] : methods)
    for (size_t seed = 0; seed < scores.size(); ++seed) {
      RunInfo r;
      r.task = task;
      r.method = method;
      r.seed = static_cast<int>(seed);
      r.total_steps = steps;
      r.steps_done = steps;
      r.finished = true;
      r.dir = "runs/" + method + "/seed-" + std::to_string(seed);
      d.runs.push_back(r);
      for (int64_t s = 10000; s <= steps; s += 10000) {
        d.rows.push_back({task, method, r.seed, s, kReportEvalScore, scores[seed], 0.0});
        d.rows.push_back({task, method, r.seed, s, kReportEvalSuccess, scores[seed] / 100, 0.0});
      }
    }
  return d;
}

TEST(BudgetNoteTest, FirstStepAboveCountsOnlyStepsEveryCurveHasAndIsStrict) {
  const Curve a = {{10, 0.0}, {20, 0.2}, {30, 0.4}, {40, 0.5}};
  const Curve b = {{10, 0.0}, {20, 0.2}, {30, 0.0}};
  EXPECT_EQ(FirstStepAbove({a}, 0.2), 30);     // 0.2 itself does not pass 20%
  EXPECT_EQ(FirstStepAbove({a, b}, 0.1), 20);  // mean 0.2 at 20
  EXPECT_EQ(FirstStepAbove({a, b}, 0.2), -1);  // 0.2 at 30; 40 is a's alone
  EXPECT_EQ(FirstStepAbove({}, 0.2), -1);
}

// Each onset is what the committed study runs show: the mean success of its first `seeds` seeds.
TEST(BudgetNoteTest, KnownOnsetsAreTheCommittedStudyRuns) {
  ASSERT_FALSE(KnownOnsets().empty());
  for (const EffectOnset& o : KnownOnsets()) {
    std::string dir_name = o.method;  // "AF-Guide" -> "af-guide"
    for (char& c : dir_name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    std::vector<std::string> dirs;
    for (int seed = 0; seed < o.seeds; ++seed)
      dirs.push_back(std::string(AFB_REPO_DIR) + "/" + o.study + "/" + o.task + "/" + dir_name +
                     "/seed-" + std::to_string(seed));
    const ReportData d = LoadRunFolders(dirs);
    std::vector<Curve> curves(o.seeds);
    for (const MetricRow& r : d.rows)
      if (r.metric == kReportEvalSuccess && r.task == o.task && r.method == o.method)
        curves.at(r.seed).emplace_back(r.env_step, r.value);
    for (int seed = 0; seed < o.seeds; ++seed) {
      ASSERT_FALSE(curves[seed].empty()) << dirs[seed];
      // a run that reached its budget (the committed files hold no checkpoint)
      ASSERT_EQ(d.runs.at(seed).steps_done, d.runs.at(seed).total_steps) << dirs[seed];
    }
    EXPECT_EQ(FirstStepAbove(curves, o.success), o.env_step) << o.task << " " << o.method;
  }
}

TEST(BudgetNoteTest, RunsThatStopBeforeTheOnsetSaySoWithTheStepAndTheCommand) {
  const EffectOnset& o = KnownOnsets().front();
  const ReportData d = Runs(o.task, 200000, {{"SAC", {0, 0, 0}}, {"AF-Guide", {0, 0, 10}}});
  const std::vector<std::string> notes = BudgetNotes(d, ReportOptions{});
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("stop at 200k env steps"), std::string::npos) << notes[0];
  EXPECT_NE(notes[0].find(std::to_string(o.env_step / 1000) + "k"), std::string::npos) << notes[0];
  EXPECT_NE(notes[0].find(o.command), std::string::npos) << notes[0];
  EXPECT_NE(notes[0].find(o.study), std::string::npos) << notes[0];
}

TEST(BudgetNoteTest, NoNoteWhenTheRunsReachTheOnsetOrAlreadyShowTheEffect) {
  const EffectOnset& o = KnownOnsets().front();
  // long enough: what they show is the claims' business
  EXPECT_TRUE(
      BudgetNotes(Runs(o.task, o.env_step, {{"SAC", {0, 0}}, {"AF-Guide", {0, 0}}}), {}).empty());
  // short, but ahead with a Welch interval above 0
  EXPECT_TRUE(
      BudgetNotes(Runs(o.task, 200000, {{"SAC", {0, 0, 0}}, {"AF-Guide", {50, 60, 70}}}), {})
          .empty());
  // short and tied: a note; another task: none
  EXPECT_EQ(BudgetNotes(Runs(o.task, 200000, {{"SAC", {0, 0}}, {"AF-Guide", {0, 0}}}), {}).size(),
            1u);
  EXPECT_TRUE(
      BudgetNotes(Runs("maze2d-medium", 200000, {{"SAC", {0, 0}}, {"AF-Guide", {0, 0}}}), {})
          .empty());
}

}  // namespace
}  // namespace afb::reports
