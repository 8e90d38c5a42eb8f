#include "reports/shared_runs.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/atomic_file.h"
#include "reports/report.h"
#include "tests/reports/run_fixture.h"

namespace afb::reports {
namespace {

namespace fs = std::filesystem;
using testing::Count;
using testing::Flat;
using testing::FreshDir;
using testing::WriteRun;

// The study's layout: SAC and AF-Guide on halfcheetah-medium, AF-Guide alone on
// halfcheetah-medium-replay, seeds 0-2; 500k env steps, an evaluation every 100k.
void WriteHalfcheetahStudy(const std::string& root) {
  for (int seed = 0; seed < 3; ++seed) {
    WriteRun(fmt::format("{}/halfcheetah-medium/sac/seed-{}", root, seed),
             {"halfcheetah-medium", "SAC", seed, 500'000, 100'000, Flat(4000 + 100 * seed)});
    WriteRun(fmt::format("{}/halfcheetah-medium/af-guide/seed-{}", root, seed),
             {"halfcheetah-medium", "AF-Guide", seed, 500'000, 100'000, Flat(6000 + 100 * seed)});
    WriteRun(
        fmt::format("{}/halfcheetah-medium-replay/af-guide/seed-{}", root, seed),
        {"halfcheetah-medium-replay", "AF-Guide", seed, 500'000, 100'000, Flat(5000 + 100 * seed)});
  }
}

ReportOptions Options(const std::string& root) {
  ReportOptions o;
  o.out_dir = root + "/report";
  o.command = "afbench report test";
  o.bootstrap_samples = 200;
  return o;
}

// The section of `md` from `heading` to the next heading of the same level.
std::string Section(const std::string& md, const std::string& heading) {
  const size_t a = md.find(heading);
  if (a == std::string::npos) return "";
  const size_t b = md.find("\n## ", a + 1);
  return md.substr(a, b == std::string::npos ? b : b - a);
}

TEST(SharedRunsTest, SacOfOneDatasetIsShownBesideTheOthersOfItsEnv) {
  const std::string root = FreshDir("shared_hc");
  WriteHalfcheetahStudy(root);
  // hopper-medium: AF-Guide alone, and no SAC on hopper anywhere: nothing to share.
  WriteRun(root + "/hopper-medium/af-guide/seed-0",
           {"hopper-medium", "AF-Guide", 0, 500'000, 100'000, Flat(1000)});
  const ReportData d = LoadRunFolders(FindRunFolders({root}));
  ASSERT_EQ(d.runs.size(), 10u + 3u);  // 10 folders and 3 copies
  int copies = 0;
  for (const RunInfo& r : d.runs) {
    if (r.shared_from.empty()) continue;
    ++copies;
    EXPECT_EQ(r.task, "halfcheetah-medium-replay");
    EXPECT_EQ(r.method, "SAC");
    EXPECT_EQ(r.shared_from, "halfcheetah-medium");
    EXPECT_NE(r.dir.find("/halfcheetah-medium/sac/"), std::string::npos) << r.dir;
  }
  EXPECT_EQ(copies, 3);
  EXPECT_EQ(SharedFrom(d, "halfcheetah-medium-replay", "SAC"), "halfcheetah-medium");
  EXPECT_EQ(SharedFrom(d, "halfcheetah-medium", "SAC"), "");  // its own
  EXPECT_EQ(SharedFrom(d, "hopper-medium", "SAC"), "");
  // The copies' rows are the originals' under the other task; the locomotion datasets of one env
  // share their score references, so the scores are the originals too.
  for (const MetricRow& r : d.rows) {
    if (r.task == "halfcheetah-medium-replay" && r.method == "SAC" &&
        r.metric == "eval/normalized_score") {
      // (progress.csv keeps 9 significant digits)
      EXPECT_NEAR(r.value, NormalizedScore(FindTask("halfcheetah-medium"), 4000 + 100 * r.seed),
                  1e-6);
    }
  }

  WriteReport(d, Options(root));
  const std::string summary = ReadFile(root + "/report/summary.md");
  const std::string replay = Section(summary, "## halfcheetah-medium-replay:");
  ASSERT_FALSE(replay.empty()) << summary;
  EXPECT_NE(replay.find("| SAC (shared) | 3 (0-2) | 500000 | 35.3 ± 0.8 |"), std::string::npos)
      << replay;
  EXPECT_NE(replay.find("- SAC: the runs of halfcheetah-medium; SAC does not read the dataset "
                        "(scored with halfcheetah-medium-replay's D4RL references)"),
            std::string::npos)
      << replay;
  EXPECT_NE(replay.find("| AF-Guide vs SAC (shared) |"), std::string::npos) << replay;
  EXPECT_EQ(Section(summary, "## halfcheetah-medium:").find("(shared)"), std::string::npos);
  EXPECT_EQ(Section(summary, "## hopper-medium:").find("SAC"), std::string::npos);
  // Each folder once in the folder list.
  EXPECT_EQ(Count(Section(summary, "## Run folders"), "/halfcheetah-medium/sac/seed-0`"), 1u);
  // The curves: SAC beside AF-Guide, its legend saying whose runs they are.
  const std::string svg = ReadFile(root + "/report/curves-halfcheetah-medium-replay.svg");
  EXPECT_EQ(Count(svg, "<polyline"), 2u);
  EXPECT_NE(svg.find(">shared: halfcheetah-medium</text>"), std::string::npos) << svg;
  // Timing: timed once, under its own task.
  const std::string timing = ReadFile(root + "/report/timing.md");
  EXPECT_NE(timing.find("- SAC: the runs of halfcheetah-medium, timed there"), std::string::npos)
      << timing;
  EXPECT_EQ(Count(timing, "/halfcheetah-medium/sac/seed-0`"), 1u) << timing;
  const std::string replay_timing = Section(timing, "## halfcheetah-medium-replay");
  ASSERT_NE(replay_timing.find("Where the time goes"), std::string::npos) << timing;
  EXPECT_EQ(replay_timing.find("| SAC |"), std::string::npos) << replay_timing;
  EXPECT_NE(Section(timing, "## halfcheetah-medium\n").find("| SAC |"), std::string::npos)
      << timing;
  // The claims: SAC's runs against AF-Guide on medium-replay, marked shared.
  const std::string claims = ReadFile(root + "/report/claims.md");
  EXPECT_NE(claims.find("| halfcheetah-medium-replay | final at 500k: AF-Guide ahead of SAC |"),
            std::string::npos)
      << claims;
  EXPECT_NE(claims.find("(3 seeds; shared: the runs of halfcheetah-medium)"), std::string::npos)
      << claims;
  fs::remove_all(root);
}

// The across-task pool counts each SAC run once, under its own task.
TEST(SharedRunsTest, AcrossTasksCountsASharedRunOnce) {
  const std::string root = FreshDir("shared_iqm");
  WriteHalfcheetahStudy(root);
  const ReportData d = LoadRunFolders(FindRunFolders({root}));
  WriteReport(d, Options(root));
  const std::string csv = ReadFile(root + "/report/across-tasks.csv");
  // SAC: one task, 3 runs; AF-Guide: two tasks, 3 runs each.
  EXPECT_NE(csv.find("SAC,mean,"), std::string::npos) << csv;
  const double sac_mean = (NormalizedScore(FindTask("halfcheetah-medium"), 4000) +
                           NormalizedScore(FindTask("halfcheetah-medium"), 4100) +
                           NormalizedScore(FindTask("halfcheetah-medium"), 4200)) /
                          3;
  EXPECT_NE(csv.find(fmt::format("SAC,mean,{:.6g},", sac_mean)), std::string::npos) << csv;
  EXPECT_NE(csv.find(",halfcheetah-medium,3,200,0\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("SAC,iqm,"), std::string::npos) << csv;
  for (size_t p = csv.find("\nSAC,"); p != std::string::npos; p = csv.find("\nSAC,", p + 1))
    EXPECT_EQ(csv.substr(p, csv.find('\n', p + 1) - p).find("replay"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",halfcheetah-medium;halfcheetah-medium-replay,3;3,"), std::string::npos)
      << csv;
  const std::string summary = ReadFile(root + "/report/summary.md");
  const std::string across = Section(summary, "## Across tasks");
  EXPECT_NE(across.find("| SAC | 1 | 3 | 3 |"), std::string::npos) << across;
  EXPECT_NE(across.find("| AF-Guide | 2 | 6 | 3 |"), std::string::npos) << across;
  EXPECT_NE(across.find("pooled here under their own task alone, not again as SAC on "
                        "halfcheetah-medium-replay (the runs of halfcheetah-medium)"),
            std::string::npos)
      << across;
  fs::remove_all(root);
}

// antmaze-umaze's SAC serves antmaze-umaze-diverse; a task's own SAC runs are never replaced; of
// two sources the one with more runs serves.
TEST(SharedRunsTest, TheSourceIsTheTaskOfTheEnvWithTheMostSacRuns) {
  const std::string root = FreshDir("shared_source");
  for (int seed = 0; seed < 2; ++seed) {
    WriteRun(fmt::format("{}/um/sac/seed-{}", root, seed),
             {"antmaze-umaze", "SAC", seed, 20'000, 10'000, Flat(0), Flat(0)});
    WriteRun(fmt::format("{}/div/af-guide/seed-{}", root, seed),
             {"antmaze-umaze-diverse", "AF-Guide", seed, 20'000, 10'000, Flat(1), Flat(0.6)});
    // walker2d: SAC on medium (2 seeds) and medium-expert (1 seed), AF-Guide on medium-replay
    WriteRun(fmt::format("{}/wm/sac/seed-{}", root, seed),
             {"walker2d-medium", "SAC", seed, 20'000, 10'000, Flat(100)});
    WriteRun(fmt::format("{}/wr/af-guide/seed-{}", root, seed),
             {"walker2d-medium-replay", "AF-Guide", seed, 20'000, 10'000, Flat(200)});
  }
  WriteRun(root + "/we/sac/seed-5",
           {"walker2d-medium-expert", "SAC", 5, 20'000, 10'000, Flat(300)});
  const ReportData d = LoadRunFolders(FindRunFolders({root}));
  EXPECT_EQ(SharedFrom(d, "antmaze-umaze-diverse", "SAC"), "antmaze-umaze");
  EXPECT_EQ(SharedFrom(d, "walker2d-medium-replay", "SAC"), "walker2d-medium");
  EXPECT_EQ(SharedFrom(d, "walker2d-medium-expert", "SAC"), "");  // has its own (and no other)
  EXPECT_EQ(SharedFrom(d, "walker2d-medium", "SAC"), "");
  int diverse_sac = 0;
  for (const RunInfo& r : d.runs)
    diverse_sac += r.task == "antmaze-umaze-diverse" && r.method == "SAC";
  EXPECT_EQ(diverse_sac, 2);
  fs::remove_all(root);
}

TEST(SharedRunsTest, SpecOfKnowsTasksEnvsAndNothingElse) {
  bool found = false;
  EXPECT_EQ(SpecOf("halfcheetah-medium-v2", "", &found).env, "halfcheetah");
  EXPECT_TRUE(found);
  const TaskSpec hopper = SpecOf("hopper", "hopper", &found);  // SAC on the env alone
  EXPECT_TRUE(found);
  EXPECT_EQ(hopper.env, "hopper");
  EXPECT_EQ(hopper.ref_max, FindTask("hopper-medium").ref_max);
  EXPECT_EQ(SpecOf("my-task", "walker2d", &found).env, "walker2d");  // the run's config env
  EXPECT_TRUE(found);
  SpecOf("my-task", "no-such-env", &found);
  EXPECT_FALSE(found);
  // Every dataset of a locomotion or antmaze env has the same references, so shared scores are
  // the originals.
  for (const TaskSpec& a : AllTasks())
    for (const TaskSpec& b : AllTasks())
      if (a.env == b.env && a.family != "maze2d") {
        EXPECT_EQ(a.ref_min, b.ref_min) << a.name << " " << b.name;
        EXPECT_EQ(a.ref_max, b.ref_max) << a.name << " " << b.name;
      }
}

// Tasks of one env with other references get the copies' scores recomputed from the return.
TEST(SharedRunsTest, RescoreRecomputesTheScoreFromTheReturn) {
  TaskSpec to;
  to.ref_min = 100;
  to.ref_max = 300;
  std::vector<MetricRow> rows = {{"a", "SAC", 0, 1000, "eval/return", 200, 0},
                                 {"a", "SAC", 0, 1000, "eval/normalized_score", 7, 0},
                                 {"a", "SAC", 0, 1000, "eval/success_rate", 0.5, 0}};
  Rescore(rows, to);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].metric, "eval/return");
  EXPECT_EQ(rows[1].metric, "eval/normalized_score");
  EXPECT_DOUBLE_EQ(rows[1].value, 50.0);
  EXPECT_EQ(rows[2].metric, "eval/success_rate");
  TaskSpec unscored;
  unscored.ref_min = unscored.ref_max = 0;
  Rescore(rows, unscored);  // no references: no score
  for (const MetricRow& r : rows) EXPECT_NE(r.metric, "eval/normalized_score");
}

}  // namespace
}  // namespace afb::reports
