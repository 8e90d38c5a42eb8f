#include "reports/report.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/error.h"
#include "reports/aggregate.h"
#include "reports/claims.h"
#include "reports/metric_sink.h"
#include "reports/plots.h"

namespace afb::reports {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  fs::path p =
      fs::temp_directory_path() / ("afb_report_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

TEST(ReportTest, NormalizedAucIsTheTrapezoidTimeAverage) {
  EXPECT_DOUBLE_EQ(NormalizedAuc({{0, 0.0}, {10, 10.0}}), 5.0);
  // (10 * 1 + 10 * (1 + 3) / 2) / 20
  EXPECT_DOUBLE_EQ(NormalizedAuc({{0, 1.0}, {10, 1.0}, {20, 3.0}}), 1.5);
  // Uneven spacing weighs by steps: (1000 * 0 + 3000 * (0 + 8) / 2) / 4000
  EXPECT_DOUBLE_EQ(NormalizedAuc({{1000, 0.0}, {2000, 0.0}, {5000, 8.0}}), 3.0);
  EXPECT_DOUBLE_EQ(NormalizedAuc({{5000, 7.0}}), 7.0);
  EXPECT_TRUE(std::isnan(NormalizedAuc({})));
}

TEST(ReportTest, StratifiedBootstrapResamplesWithinEachTask) {
  // Every stratified resample keeps four 0s and four 10s, so the IQM never moves; an unstratified
  // bootstrap over the pooled eight would.
  const IqmInterval fixed = StratifiedBootstrapIqm({{0, 0, 0, 0}, {10, 10, 10, 10}}, 500, 1);
  EXPECT_DOUBLE_EQ(fixed.iqm, 5.0);
  EXPECT_DOUBLE_EQ(fixed.lo, 5.0);
  EXPECT_DOUBLE_EQ(fixed.hi, 5.0);
  // A varying stratum gives an interval that contains the point estimate.
  const IqmInterval v = StratifiedBootstrapIqm({{1, 2, 3, 4, 5, 6, 7, 8}}, 2000, 3);
  EXPECT_DOUBLE_EQ(v.iqm, 4.5);
  EXPECT_LT(v.lo, 4.5);
  EXPECT_GT(v.hi, 4.5);
  EXPECT_GE(v.lo, 1.0);
  EXPECT_LE(v.hi, 8.0);
  // Same seed, same interval.
  const IqmInterval w = StratifiedBootstrapIqm({{1, 2, 3, 4, 5, 6, 7, 8}}, 2000, 3);
  EXPECT_EQ(v.lo, w.lo);
  EXPECT_EQ(v.hi, w.hi);
}

TEST(ReportTest, SummariesGiveFinalBestAndAucPerSeed) {
  std::vector<MetricRow> rows;
  // seed 0: 0, 10, 4 ; seed 1: 2, 2, 8 (steps 1000, 2000, 3000)
  const double v[2][3] = {{0, 10, 4}, {2, 2, 8}};
  for (int seed = 0; seed < 2; ++seed)
    for (int i = 0; i < 3; ++i)
      rows.push_back({"maze2d-umaze", "AF-Guide", seed, 1000 * (i + 1), "eval/normalized_score",
                      v[seed][i], 0});
  rows.push_back({"maze2d-umaze", "SAC", 0, 3000, "eval/normalized_score", 1, 0});
  const auto s = Summaries(rows, "eval/normalized_score", /*last_k=*/2);
  ASSERT_EQ(s.size(), 2u);
  const MethodSummary& g = s[0];
  EXPECT_EQ(g.method, "AF-Guide");
  EXPECT_EQ(g.seeds, (std::vector<int>{0, 1}));
  EXPECT_EQ(g.env_step, 3000);
  EXPECT_EQ(g.final_value.per_seed, (std::vector<double>{7, 5}));  // mean of the last two
  EXPECT_DOUBLE_EQ(g.final_value.mean, 6);
  EXPECT_NEAR(g.final_value.std, std::sqrt(2.0), 1e-12);
  EXPECT_EQ(g.best.per_seed, (std::vector<double>{10, 8}));
  // AUC seed 0: (5 + 7) / 2 = 6; seed 1: (2 + 5) / 2 = 3.5
  EXPECT_EQ(g.auc.per_seed, (std::vector<double>{6, 3.5}));
  EXPECT_EQ(s[1].seeds.size(), 1u);
  EXPECT_EQ(s[1].final_value.std, 0.0);
}

// A run folder as `afbench train` leaves it: config.json, progress.csv, checkpoint/LATEST.
void MakeRun(const std::string& dir, const std::string& method, int seed, int64_t steps_done,
             int64_t total, double slope, const std::string& task = "maze2d-umaze") {
  fs::create_directories(dir + "/checkpoint");
  WriteFileAtomic(dir + "/config.json",
                  fmt::format("{{\"task\": \"{}\", \"env\": \"{}\", "
                              "\"seed\": {}, \"total_steps\": {}, \"eval_every\": 1000, "
                              "\"eval_episodes\": 2, \"preset\": \"smoke\", "
                              "\"commit\": \"abc123\"}}\n",
                              task, task, seed, total));
  WriteFileAtomic(dir + "/checkpoint/LATEST", std::to_string(steps_done));
  MetricSink sink(dir + "/progress.csv", task, method, seed, -1);
  for (int64_t step = 1000; step <= steps_done; step += 1000) {
    sink.Log(step, "eval/normalized_score", slope * step / 1000.0 + seed, 1.0);
    sink.Log(step, "eval/success_rate", 0.5, 1.0);
    sink.Log(step, "time/env_steps_per_s", 500.0, 1.0);
    sink.Log(step, "time/update_ms", 4.0, 1.0);
  }
  sink.Flush();
}

// A run folder marked failed (it diverged) is listed as diverged, never scored: its rows before
// the divergence would otherwise show as its best.
TEST(ReportTest, DivergedRunIsListedNotScored) {
  const std::string root = TempDir("diverged");
  MakeRun(root + "/sac/seed-0", "SAC", 0, 3000, 3000, 1.0);
  MakeRun(root + "/af-guide/seed-0", "AF-Guide", 0, 2000, 3000, 50.0);
  WriteFileAtomic(root + "/af-guide/seed-0/failed.json",
                  "{\"reason\": \"diverged\", \"step\": 2105, \"quantity\": \"actor loss\", "
                  "\"value\": \"nan\"}\n");
  const ReportData data = LoadRunFolders(FindRunFolders({root}));
  ASSERT_EQ(data.runs.size(), 1u);
  EXPECT_EQ(data.runs[0].method, "SAC");
  for (const MetricRow& r : data.rows) EXPECT_EQ(r.method, "SAC");
  ASSERT_EQ(data.diverged.size(), 1u);
  EXPECT_NE(data.diverged[0].find("diverged at env step 2105 (actor loss nan)"), std::string::npos)
      << data.diverged[0];
  ReportOptions o;
  o.out_dir = root + "/report";
  o.last_k = 1;
  o.command = "afbench report test";
  WriteReport(data, o);
  const std::string md = ReadFile(root + "/report/summary.md");
  EXPECT_NE(md.find("1 run(s) diverged and are not scored"), std::string::npos) << md;
  EXPECT_EQ(md.find("AF-Guide |"), std::string::npos) << md;
  fs::remove_all(root);
}

TEST(ReportTest, ReportFromAPartialSetOfRunFolders) {
  const std::string root = TempDir("partial");
  MakeRun(root + "/sac/seed-0", "SAC", 0, 3000, 3000, 1.0);
  MakeRun(root + "/sac/seed-1", "SAC", 1, 3000, 3000, 1.0);
  MakeRun(root + "/af-guide/seed-0", "AF-Guide", 0, 2000, 3000, 5.0);  // unfinished
  WriteFileAtomic(root + "/af-guide/seed-0/pretrain.json",
                  "{\"planner\": \"afdt\", \"updates\": 200, \"wall_s\": 12.5}\n");
  // A trajectories.csv for the maze plot.
  WriteFileAtomic(root + "/af-guide/seed-0/trajectories.csv",
                  "method,episode,step,x,y,goal_x,goal_y\n"
                  "AF-Guide,0,0,3,1,3.1,1.0\nAF-Guide,0,1,3.1,1.0,3.2,1.1\nAF-Guide,0,2,3.2,1.1,,\n"
                  "AF-Guide,1,0,3,2,,\nAF-Guide,1,1,2.9,2.1,,\n");

  const std::vector<std::string> found = FindRunFolders({root});
  ASSERT_EQ(found.size(), 3u);
  // Only two of the three folders: SAC seed 1 and AF-Guide seed 0.
  const ReportData data = LoadRunFolders({root + "/sac/seed-1", root + "/af-guide/seed-0"});
  ASSERT_EQ(data.runs.size(), 2u);
  EXPECT_EQ(data.runs[0].method, "SAC");  // paper order
  EXPECT_TRUE(data.runs[0].finished);
  EXPECT_FALSE(data.runs[1].finished);
  EXPECT_EQ(data.runs[1].steps_done, 2000);
  EXPECT_DOUBLE_EQ(data.runs[1].wall_s, 4.0);  // 2 intervals of 1000 steps at 500 steps/s
  EXPECT_DOUBLE_EQ(data.runs[1].pretrain_s, 12.5);

  ReportOptions o;
  o.out_dir = root + "/report";
  o.last_k = 1;
  o.command = "afbench report test";
  const auto written = WriteReport(data, o);
  EXPECT_EQ(written.size(), 5u);
  for (const char* f : {"summary.md", "timing.md", "claims.md", "curves-maze2d-umaze.svg",
                        "trajectories-maze2d-umaze.svg"})
    EXPECT_TRUE(fs::exists(o.out_dir + "/" + f)) << f;
  const std::string md = ReadFile(o.out_dir + "/summary.md");
  // SAC seed 1 final = 3 + 1; AF-Guide seed 0 final = 10 + 0 at step 2000.
  EXPECT_NE(md.find("| SAC | 1 (1) | 3000 | 4.0 ± 0.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| AF-Guide | 1 (0) | 2000 | 10.0 ± 0.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| AF-Guide vs SAC |"), std::string::npos) << md;
  EXPECT_EQ(md.find("AF-Guide vs AF-Guide[SAC]"), std::string::npos) << md;  // did not run
  EXPECT_NE(md.find("preset smoke"), std::string::npos) << md;
  EXPECT_NE(md.find("cores)"), std::string::npos) << md;  // the machine
  EXPECT_NE(md.find("| no |"), std::string::npos) << md;  // the unfinished folder
  EXPECT_GE(Count(md, "_preset smoke"), 3u);              // every table states its protocol
  const std::string timing = ReadFile(o.out_dir + "/timing.md");
  EXPECT_NE(timing.find("afdt 200 updates, 12.5s"), std::string::npos) << timing;
  EXPECT_NE(timing.find("| 4.00 |"), std::string::npos) << timing;  // update ms
  EXPECT_NE(timing.find("| 500 |"), std::string::npos) << timing;   // env steps/s
  const std::string svg = ReadFile(o.out_dir + "/curves-maze2d-umaze.svg");
  EXPECT_EQ(Count(svg, "<polyline"), 2u);
  EXPECT_NE(svg.find("AF-Guide"), std::string::npos);
  fs::remove_all(root);
}

// The Welch interval against values worked by hand, with exact t quantiles (the t density
// integrated numerically) as the reference.
TEST(ReportTest, WelchDifferenceMatchesTheTInterval) {
  // equal variances 1, n 3 and 3: se = sqrt(2/3), df = 4, t = 2.7764
  const DifferenceInterval a = WelchDifference({4, 5, 6}, {1, 2, 3});
  EXPECT_DOUBLE_EQ(a.diff, 3.0);
  EXPECT_NEAR(a.df, 4.0, 1e-12);
  EXPECT_NEAR(a.lo, 3.0 - 2.7764 * std::sqrt(2.0 / 3.0), 1e-4);
  EXPECT_NEAR(a.hi, 3.0 + 2.7764 * std::sqrt(2.0 / 3.0), 1e-4);
  // unequal: a = {10, 12, 17, 13, 9} (var 9.7), b = {1, 2, 3, 4} (var 1.6667): df 5.5607 and,
  // with the exact t quantile there (2.49454, by integrating the t density), [5.8705, 13.5295]
  const DifferenceInterval b = WelchDifference({10, 12, 17, 13, 9}, {1, 2, 3, 4});
  EXPECT_NEAR(b.diff, 9.7, 1e-12);
  EXPECT_NEAR(b.df, 5.5607, 1e-4);
  EXPECT_NEAR(b.lo, 5.8705, 0.005);
  EXPECT_NEAR(b.hi, 13.5295, 0.005);
  // quantiles: exact at table points, monotone between, the normal's far out
  EXPECT_NEAR(TQuantile975(4), 2.7764, 1e-4);
  EXPECT_NEAR(TQuantile975(30), 2.0423, 1e-4);
  EXPECT_NEAR(TQuantile975(4.5), 2.6589, 0.005);  // between table points
  EXPECT_NEAR(TQuantile975(1e9), 1.95996, 1e-4);
  // identical values: a zero-width interval; one value or none: no interval
  const DifferenceInterval same = WelchDifference({2, 2, 2}, {2, 2, 2});
  EXPECT_EQ(same.lo, 0.0);
  EXPECT_EQ(same.hi, 0.0);
  EXPECT_TRUE(std::isnan(WelchDifference({1}, {1, 2}).lo));
  EXPECT_TRUE(std::isnan(WelchDifference({}, {1}).diff));
}

// Claims: a "better" claim is supported only when the interval clears zero, and claims on tasks
// without runs say they were not tested.
TEST(ReportTest, ClaimsAreCheckedPerTaskWithIntervals) {
  const std::string root = TempDir("claims");
  for (int seed = 0; seed < 3; ++seed) {
    MakeRun(fmt::format("{}/sac/seed-{}", root, seed), "SAC", seed, 3000, 3000, 1.0);
    MakeRun(fmt::format("{}/af-guide/seed-{}", root, seed), "AF-Guide", seed, 3000, 3000, 5.0);
  }
  const ReportData data = LoadRunFolders(FindRunFolders({root}));
  ReportOptions o;
  o.last_k = 1;
  const std::string md = ClaimsMarkdown(data, o);
  // Claim 1 covers maze2d-*: AF-Guide's AUC (10 + seed) beats SAC's (2 + seed) on every seed.
  const size_t c1 = md.find("## Claim 1:");
  const size_t c2 = md.find("## Claim 2:");
  ASSERT_NE(c1, std::string::npos) << md;
  ASSERT_NE(c2, std::string::npos) << md;
  const std::string claim1 = md.substr(c1, c2 - c1);
  EXPECT_NE(claim1.find("| maze2d-umaze | AUC of score | 11.0 ± 1.0 (3) | 3.0 ± 1.0 (3) | +8.0"),
            std::string::npos)
      << claim1;
  EXPECT_NE(claim1.find("**supported**"), std::string::npos) << claim1;
  EXPECT_NE(claim1.find("1 of 1 task(s) support it"), std::string::npos) << claim1;
  // Antmaze and the ablations did not run.
  EXPECT_NE(md.substr(c2).find("Not tested here"), std::string::npos) << md;
  EXPECT_EQ(Count(md, "Not tested here"), 7u) << md;
  // One seed of a method is never enough for a verdict.
  const ReportData one = LoadRunFolders({root + "/sac/seed-0", root + "/af-guide/seed-0"});
  EXPECT_NE(ClaimsMarkdown(one, o).find("needs 2 or more seeds"), std::string::npos);
  fs::remove_all(root);
}

// The section of claim `k` in a claims.md.
std::string ClaimSection(const std::string& md, int k) {
  const size_t a = md.find(fmt::format("## Claim {}:", k));
  const size_t b = md.find(fmt::format("## Claim {}:", k + 1));
  return a == std::string::npos ? "" : md.substr(a, b == std::string::npos ? b : b - a);
}

// The other verdicts: a "better" claim whose interval lies below 0 is contradicted, one whose
// interval straddles 0 is not resolved at n seeds (with the sign of the mean difference); a
// "similar" claim is supported only when the whole interval lies within 10% of the second
// method's mean, and contradicted when it excludes 0 outside that margin.
TEST(ReportTest, ClaimsAreContradictedOrUnresolvedOrSupportedByTheInterval) {
  const std::string root = TempDir("claims2");
  for (int seed = 0; seed < 3; ++seed) {
    // maze2d-umaze (claim 1, AUC): SAC clearly ahead of AF-Guide
    MakeRun(fmt::format("{}/u/sac/seed-{}", root, seed), "SAC", seed, 3000, 3000, 5.0);
    MakeRun(fmt::format("{}/u/af-guide/seed-{}", root, seed), "AF-Guide", seed, 3000, 3000, 1.0);
    // maze2d-medium (claims 1 and 4): AF-Guide barely ahead of SAC within the seed spread
    // (score = slope * step / 1000 + seed); AF-Guide[SAC] the same as SAC
    const std::string med = "maze2d-medium";
    MakeRun(fmt::format("{}/m/sac/seed-{}", root, seed), "SAC", seed, 3000, 3000, 1.0, med);
    MakeRun(fmt::format("{}/m/af-guide/seed-{}", root, seed), "AF-Guide", 2 - seed, 3000, 3000,
            1.05, med);
    MakeRun(fmt::format("{}/m/af-guide-sac/seed-{}", root, seed), "AF-Guide[SAC]", seed, 3000, 3000,
            1.0, med);
    // maze2d-large (claim 1): the same scores for both, e.g. neither ever reaches the goal
    for (const char* m : {"sac", "af-guide"})
      MakeRun(fmt::format("{}/l/{}/seed-{}", root, m, seed),
              m == std::string("sac") ? "SAC" : "AF-Guide", seed, 3000, 3000, 0.0, "maze2d-large");
  }
  ReportOptions o;
  o.last_k = 1;
  const std::string md = ClaimsMarkdown(LoadRunFolders(FindRunFolders({root})), o);
  const std::string claim1 = ClaimSection(md, 1);
  EXPECT_NE(claim1.find("| maze2d-umaze | AUC of score | 3.0 ± 1.0 (3) | 11.0 ± 1.0 (3) | -8.0"),
            std::string::npos)
      << claim1;
  EXPECT_NE(claim1.find("**contradicted**"), std::string::npos) << claim1;
  EXPECT_NE(claim1.find("*not resolved at 3 + 3 seeds* (mean difference in the claimed direction)"),
            std::string::npos)
      << claim1;
  EXPECT_NE(claim1.find("*not resolved at 3 + 3 seeds* (no difference)"), std::string::npos)
      << claim1;
  EXPECT_NE(claim1.find("0 of 3 task(s) support it, 1 contradicted, 2 not resolved."),
            std::string::npos)
      << claim1;
  const std::string claim4 = ClaimSection(md, 4);
  EXPECT_NE(claim4.find("| maze2d-medium | final score |"), std::string::npos) << claim4;
  // the same scores seed by seed, but a seed spread of 1 against a margin of 0.4: the unpaired
  // interval [-2.3, +2.3] cannot show them similar
  EXPECT_NE(claim4.find("+0.0 [-2.3, +2.3] | *not resolved at 3 + 3 seeds*"), std::string::npos)
      << claim4;
  EXPECT_EQ(md.find("consistent"), std::string::npos) << md;
  // with scores ten times larger the same spread fits the 10% margin: supported
  for (int seed = 0; seed < 3; ++seed)
    for (const char* m : {"sac", "af-guide-sac"})
      MakeRun(fmt::format("{}/m/{}/seed-{}", root, m, seed),
              m == std::string("sac") ? "SAC" : "AF-Guide[SAC]", seed, 3000, 3000, 10.0,
              "maze2d-medium");
  const std::string claim4b =
      ClaimSection(ClaimsMarkdown(LoadRunFolders(FindRunFolders({root})), o), 4);
  EXPECT_NE(claim4b.find("**supported** (within ±3.1)"), std::string::npos) << claim4b;
  EXPECT_NE(claim4b.find("1 of 1 task(s) support it"), std::string::npos) << claim4b;

  // AF-Guide[SAC] far below SAC on maze2d-medium: "similar" is contradicted, naming the side.
  for (int seed = 0; seed < 3; ++seed)
    MakeRun(fmt::format("{}/m/af-guide-sac/seed-{}", root, seed), "AF-Guide[SAC]", seed, 3000, 3000,
            0.1, "maze2d-medium");
  const std::string md2 = ClaimsMarkdown(LoadRunFolders(FindRunFolders({root})), o);
  EXPECT_NE(ClaimSection(md2, 4).find("**contradicted** (AF-Guide[SAC] is worse)"),
            std::string::npos)
      << ClaimSection(md2, 4);
  fs::remove_all(root);
}

TEST(ReportTest, TrajectoriesSvgDrawsTheMazePathsAndTargets) {
  std::vector<TrajectoryPoint> pts;
  for (int k = 0; k < 10; ++k)
    pts.push_back({"AF-Guide", 0, k, 3.0 - 0.1 * k, 1.0, 2.9 - 0.1 * k, 1.0});
  for (int k = 0; k < 5; ++k) pts.push_back({"AF-Guide", 1, k, 3.0, 3.0 - 0.2 * k, NAN, NAN});
  const std::string svg =
      TrajectoriesSvg("maze2d-umaze", "test", {{"SAC", 0, {}}, {"AF-Guide", 2, pts}});
  EXPECT_EQ(Count(svg, "<polyline"), 2u);   // two episodes of AF-Guide, none of SAC
  EXPECT_EQ(Count(svg, "r=\"2.2\""), 10u);  // ten planner targets of episode 0
  EXPECT_NE(svg.find("AF-Guide (seed 2, 2 episodes)"), std::string::npos);
  // The 5 x 5 U maze has 18 wall cells, drawn once per panel.
  EXPECT_EQ(Count(svg, "fill=\"#555\""), 2u * 18u);
  EXPECT_NO_THROW(TrajectoriesSvg("antmaze-medium", "ant", {{"SAC", 0, {}}}));
  EXPECT_THROW(TrajectoriesSvg("hopper", "no maze", {}), Error);
}

TEST(ReportTest, BadInputsAreErrors) {
  EXPECT_THROW(FindRunFolders({"/nonexistent/afb/runs"}), Error);
  const std::string dir = TempDir("bad");
  // The same (task, method, seed) in two folders is ambiguous.
  MakeRun(dir + "/a/sac/seed-0", "SAC", 0, 2000, 2000, 1.0);
  MakeRun(dir + "/b/sac/seed-0", "SAC", 0, 1000, 2000, 1.0);
  EXPECT_THROW(LoadRunFolders(FindRunFolders({dir + "/a", dir + "/b"})), Error);
  EXPECT_EQ(LoadRunFolders(FindRunFolders({dir + "/a"})).runs.size(), 1u);
  WriteFileAtomic(dir + "/t.csv", "method,episode,step,x,y\n");
  EXPECT_THROW(ReadTrajectories(dir + "/t.csv"), Error);
  WriteFileAtomic(dir + "/t.csv", "method,episode,step,x,y,goal_x,goal_y\nSAC,0,zero,1,2,,\n");
  EXPECT_THROW(ReadTrajectories(dir + "/t.csv"), Error);
  ReportOptions o;
  o.out_dir = dir + "/out";
  EXPECT_THROW(WriteReport(ReportData{}, o), Error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace afb::reports
