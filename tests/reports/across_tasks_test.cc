#include "reports/across_tasks.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "core/atomic_file.h"
#include "reports/metric_sink.h"
#include "reports/report.h"
#include "tests/reports/run_fixture.h"

namespace afb::reports {
namespace {

namespace fs = std::filesystem;
using testing::Count;
using testing::FreshDir;

// A finished run folder whose last evaluation scored `final_score` (`metric` at steps 1000 and
// 2000; the first evaluation scores 0).
void MakeRun(const std::string& dir, const std::string& task, const std::string& method, int seed,
             double final_score, const char* metric = "eval/normalized_score") {
  fs::create_directories(dir);
  WriteFileAtomic(dir + "/config.json",
                  fmt::format("{{\"task\": \"{}\", \"env\": \"{}\", \"seed\": {}, "
                              "\"total_steps\": 2000, \"eval_every\": 1000, \"eval_episodes\": 2, "
                              "\"preset\": \"smoke\", \"commit\": \"abc123\"}}\n",
                              task, task, seed));
  MetricSink sink(dir + "/progress.csv", task, method, seed, -1);
  sink.Log(1000, metric, 0.0, 1.0);
  sink.Log(2000, metric, final_score, 2.0);
  sink.Flush();
}

// One finished run per score, seeds 0, 1, ... in `dir`/seed-<k>.
void MakeRuns(const std::string& dir, const std::string& task, const std::string& method,
              const std::vector<double>& scores) {
  for (size_t seed = 0; seed < scores.size(); ++seed)
    MakeRun(fmt::format("{}/seed-{}", dir, seed), task, method, int(seed), scores[seed]);
}

// SAC (4 seeds) and AF-Guide (3) on maze2d-medium and maze2d-umaze, in `root`/{m,u}/<method>.
void MakeTwoTaskRuns(const std::string& root) {
  MakeRuns(root + "/m/sac", "maze2d-medium", "SAC", {0, 5, 60, 100});
  MakeRuns(root + "/u/sac", "maze2d-umaze", "SAC", {10, 20, 30, 46});
  MakeRuns(root + "/m/af-guide", "maze2d-medium", "AF-Guide", {50, 51, 52});
  MakeRuns(root + "/u/af-guide", "maze2d-umaze", "AF-Guide", {70, 71, 72});
}

ReportOptions Options(const std::string& root) {
  ReportOptions o;
  o.out_dir = root + "/report";
  o.last_k = 1;
  o.command = "afbench report test";
  return o;
}

TEST(AcrossTasksTest, ThresholdsRunFromBelowTheLowestScoreToTheHighest) {
  const std::vector<double> t = ProfileThresholds({12, 47.5, 30, 3}, 101);
  ASSERT_EQ(t.size(), 101u);
  EXPECT_LT(t.front(), 3.0);
  EXPECT_GE(t.back(), 47.5);
  // On steps of 5: a tenth of the range, 4.45, rounded up to 1, 2 or 5 times a power of ten.
  EXPECT_DOUBLE_EQ(t.front(), 0.0);
  EXPECT_DOUBLE_EQ(t.back(), 50.0);
  for (size_t k = 1; k < t.size(); ++k) EXPECT_GT(t[k], t[k - 1]);
  // A lowest score on a step still gets a threshold below it.
  EXPECT_LT(ProfileThresholds({0, 40}, 11).front(), 0.0);
  // One value, or none, still spans a range.
  const std::vector<double> one = ProfileThresholds({5, 5}, 3);
  EXPECT_LT(one.front(), 5.0);
  EXPECT_GE(one.back(), 5.0);
  EXPECT_EQ(ProfileThresholds({}, 2).size(), 2u);
}

// Two tasks with a normalized score: the across-task table (numbers checked against
// scipy.stats.trim_mean and numpy), its CSV files and the profile plot; a diverged run is not
// among the runs.
TEST(AcrossTasksTest, TwoScoredTasksGiveTheAcrossTaskSection) {
  const std::string root = FreshDir("across_two");
  MakeTwoTaskRuns(root);
  const std::string failed = root + "/u/af-guide/seed-3";  // diverged: never scored
  MakeRun(failed, "maze2d-umaze", "AF-Guide", 3, 1000);
  WriteFileAtomic(failed + "/failed.json",
                  "{\"reason\": \"diverged\", \"step\": 1500, \"quantity\": \"critic loss\", "
                  "\"value\": \"inf\"}\n");

  const ReportData data = LoadRunFolders(FindRunFolders({root}));
  const ReportOptions o = Options(root);
  const AcrossTasksView v = AcrossTasksOf(data, o);
  ASSERT_TRUE(v.Shown());
  ASSERT_EQ(v.methods.size(), 2u);
  EXPECT_EQ(v.methods[0].method, "SAC");  // paper order
  EXPECT_EQ(v.methods[1].strata, (std::vector<std::vector<double>>{{50, 51, 52}, {70, 71, 72}}));
  // SAC pooled: 0 5 10 20 30 46 60 100; IQM (10 + 20 + 30 + 46) / 4, mean 271 / 8, median 25
  EXPECT_DOUBLE_EQ(v.methods[0].scores.iqm.value, 26.5);
  EXPECT_DOUBLE_EQ(v.methods[0].scores.mean.value, 33.875);
  EXPECT_DOUBLE_EQ(v.methods[0].scores.median.value, 25.0);

  const std::vector<std::string> written = WriteReport(data, o);
  for (const char* f : {"across-tasks.csv", "performance-profile.csv", "performance-profile.svg"})
    EXPECT_TRUE(fs::exists(o.out_dir + "/" + f)) << f;
  const std::string md = ReadFile(o.out_dir + "/summary.md");
  EXPECT_NE(md.find("## Across tasks: final normalized score"), std::string::npos) << md;
  EXPECT_NE(md.find("| SAC | 2 | 8 | 4 | 26.5 ["), std::string::npos) << md;
  EXPECT_NE(md.find("] | 33.9 ["), std::string::npos) << md;
  EXPECT_NE(md.find("] | 25.0 ["), std::string::npos) << md;
  EXPECT_NE(md.find("| AF-Guide | 2 | 6 | 3 | "), std::string::npos) << md;
  EXPECT_NE(md.find("at 3-4 runs per task these intervals are too narrow"), std::string::npos)
      << md;
  EXPECT_NE(md.find("2000 stratified bootstrap resamples per method"), std::string::npos) << md;
  EXPECT_NE(md.find("(performance-profile.svg)"), std::string::npos) << md;
  EXPECT_NE(md.find("(across-tasks.csv)"), std::string::npos) << md;
  EXPECT_EQ(md.find("did not all run on the same tasks"), std::string::npos) << md;

  const std::string csv = ReadFile(o.out_dir + "/across-tasks.csv");
  EXPECT_EQ(
      csv.rfind("method,statistic,value,ci_low,ci_high,tasks,runs_per_task,resamples,seed\n", 0),
      0u)
      << csv;
  EXPECT_NE(csv.find("\nSAC,iqm,26.5,"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",maze2d-medium;maze2d-umaze,4;4,2000,0\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\nAF-Guide,median,61,"), std::string::npos) << csv;
  EXPECT_EQ(Count(csv, "\n"), 7u);  // header + 2 methods x 3 statistics
  const std::string profile = ReadFile(o.out_dir + "/performance-profile.csv");
  EXPECT_EQ(Count(profile, "\n"), 1u + 2u * kProfileThresholds);
  // thresholds -10 to 100 (scores 0 to 100 on steps of 10, the first below the lowest)
  EXPECT_EQ(profile.find("\nSAC,-10,1,1,1\n"), profile.find('\n')) << profile.substr(0, 200);
  EXPECT_NE(profile.find("\nSAC,100,0,0,0\nAF-Guide,-10,1,1,1\n"), std::string::npos);
  const std::string svg = ReadFile(o.out_dir + "/performance-profile.svg");
  EXPECT_EQ(Count(svg, "<polyline"), 2u);  // one line and one band per method
  EXPECT_EQ(Count(svg, "<polygon"), 2u);
  EXPECT_NE(svg.find("AF-Guide"), std::string::npos);
  EXPECT_NE(svg.find("2 tasks pooled"), std::string::npos);
  fs::remove_all(root);
}

// Methods on different task sets: each other method beside SAC on the tasks both ran, IQMs over
// those tasks only and the difference with its interval.
TEST(AcrossTasksTest, AMethodOnFewerTasksIsComparedBesideSacOnTheTasksBothRan) {
  const std::string root = FreshDir("across_beside");
  MakeTwoTaskRuns(root);
  MakeRuns(root + "/l/sac", "maze2d-large", "SAC", {1, 2, 3, 4});  // SAC alone
  const ReportData data = LoadRunFolders(FindRunFolders({root}));
  const ReportOptions o = Options(root);
  const AcrossTasksView v = AcrossTasksOf(data, o);
  ASSERT_EQ(v.beside_sac.size(), 1u);
  const BesideSac& b = v.beside_sac[0];
  EXPECT_EQ(b.method, "AF-Guide");
  EXPECT_EQ(b.tasks, (std::vector<std::string>{"maze2d-medium", "maze2d-umaze"}));
  // AF-Guide 50 51 52 70 71 72: IQM (51 + 52 + 70 + 71) / 4; SAC on the same two tasks, without
  // maze2d-large: 0 5 10 20 30 46 60 100, IQM 26.5 (its row over three tasks differs)
  EXPECT_DOUBLE_EQ(b.iqm.value, 61.0);
  EXPECT_DOUBLE_EQ(b.sac_iqm.value, 26.5);
  EXPECT_DOUBLE_EQ(b.difference.value, 34.5);
  EXPECT_NE(v.methods[0].scores.iqm.value, 26.5);
  for (const Estimate& e : {b.iqm, b.sac_iqm, b.difference}) {
    EXPECT_LE(e.lo, e.value);
    EXPECT_GE(e.hi, e.value);
    EXPECT_LT(e.lo, e.hi);
  }
  WriteReport(data, o);
  const std::string md = ReadFile(o.out_dir + "/summary.md");
  EXPECT_NE(md.find("the table below compares on the tasks both ran"), std::string::npos) << md;
  EXPECT_NE(md.find("### Beside SAC on the tasks both ran"), std::string::npos) << md;
  EXPECT_NE(md.find("| AF-Guide | maze2d-medium, maze2d-umaze | 6 (8) | 61.0 ["), std::string::npos)
      << md;
  EXPECT_NE(md.find("] | 26.5 ["), std::string::npos) << md;
  EXPECT_NE(md.find(" | +34.5 ["), std::string::npos) << md;
  fs::remove_all(root);
}

// One scored task, or a second task without a normalized score: no across-task section and none
// of its files.
TEST(AcrossTasksTest, ASingleScoredTaskHasNoAcrossTaskSection) {
  const std::string root = FreshDir("across_one");
  for (int seed = 0; seed < 3; ++seed) {
    MakeRun(fmt::format("{}/u/sac/seed-{}", root, seed), "maze2d-umaze", "SAC", seed, 10 * seed);
    MakeRun(fmt::format("{}/r/sac/seed-{}", root, seed), "reacher", "SAC", seed, -5.0 * seed,
            "eval/return");
  }
  for (const std::vector<std::string>& roots :
       {std::vector<std::string>{root + "/u"},
        std::vector<std::string>{root + "/u", root + "/r"}}) {
    const ReportData data = LoadRunFolders(FindRunFolders(roots));
    const ReportOptions o = Options(root);
    fs::remove_all(o.out_dir);
    EXPECT_FALSE(AcrossTasksOf(data, o).Shown());
    WriteReport(data, o);
    const std::string md = ReadFile(o.out_dir + "/summary.md");
    EXPECT_EQ(md.find("Across tasks"), std::string::npos) << md;
    EXPECT_EQ(md.find("performance-profile"), std::string::npos) << md;
    for (const char* f : {"across-tasks.csv", "performance-profile.csv", "performance-profile.svg"})
      EXPECT_FALSE(fs::exists(o.out_dir + "/" + f)) << f;
  }
  fs::remove_all(root);
}

}  // namespace
}  // namespace afb::reports
