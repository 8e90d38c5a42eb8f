#include "reports/report.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "reports/aggregate.h"
#include "reports/metric_sink.h"
#include "reports/plots.h"
#include "tests/reports/run_fixture.h"

namespace afb::reports {
namespace {

namespace fs = std::filesystem;
using testing::Count;
using testing::FreshDir;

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
  const std::string root = FreshDir("report_diverged");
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

// A committed run folder keeps config.json, progress.csv and events.log but no checkpoint: its
// events.log's last "finish step=N" line says whether it finished.
TEST(ReportTest, CommittedRunFolderFinishedByItsEventsLog) {
  const std::string root = FreshDir("report_committed");
  MakeRun(root + "/sac/seed-0", "SAC", 0, 3000, 3000, 1.0);
  MakeRun(root + "/sac/seed-1", "SAC", 1, 3000, 3000, 1.0);
  MakeRun(root + "/sac/seed-2", "SAC", 2, 2000, 3000, 1.0);
  for (int seed = 0; seed < 3; ++seed)
    fs::remove_all(fmt::format("{}/sac/seed-{}/checkpoint", root, seed));
  WriteFileAtomic(root + "/sac/seed-0/events.log",
                  "start step=0\ncheckpoint step=3000\nfinish step=3000 wall_s=12.0\n");
  // stopped and resumed short of the budget: an earlier, shorter finish does not count
  WriteFileAtomic(root + "/sac/seed-2/events.log",
                  "start step=0\nfinish step=1000 wall_s=4.0\nresume step=1000\n");
  const ReportData data = LoadRunFolders(FindRunFolders({root}));
  ASSERT_EQ(data.runs.size(), 3u);
  EXPECT_TRUE(data.runs[0].finished);
  EXPECT_FALSE(data.runs[1].finished);  // no events.log, no checkpoint
  EXPECT_FALSE(data.runs[2].finished);
  fs::remove_all(root);
}

// The machines a run's sessions ran on come from events.log's start, resume and extend lines;
// the tables name them, and the runs that do not record one.
TEST(ReportTest, RunMachinesFromTheirEventsLogs) {
  const std::string root = FreshDir("report_machines");
  MakeRun(root + "/sac/seed-0", "SAC", 0, 3000, 3000, 1.0);
  MakeRun(root + "/sac/seed-1", "SAC", 1, 3000, 3000, 1.0);
  MakeRun(root + "/sac/seed-2", "SAC", 2, 3000, 3000, 1.0);
  WriteFileAtomic(root + "/sac/seed-0/events.log",
                  "start method=SAC seed=0 steps=3000 beta=0 commit=abc machine=\"CPU A (2 "
                  "cores)\"\ncheckpoint step=1000\nresume step=1000 commit=abc machine=\"CPU B (8 "
                  "cores)\"\nfinish step=3000 wall_s=3.0\n");
  WriteFileAtomic(root + "/sac/seed-1/events.log",
                  "start method=SAC seed=1 steps=3000 beta=0 commit=abc machine=\"CPU A (2 "
                  "cores)\"\nnote machine=\"not a session\"\nfinish step=3000 wall_s=3.0\n");
  WriteFileAtomic(root + "/sac/seed-2/events.log", "start step=0\nfinish step=3000 wall_s=3.0\n");
  const ReportData data = LoadRunFolders(FindRunFolders({root}));
  ASSERT_EQ(data.runs.size(), 3u);
  EXPECT_EQ(data.runs[0].machines, (std::set<std::string>{"CPU A (2 cores)", "CPU B (8 cores)"}));
  EXPECT_EQ(data.runs[1].machines, (std::set<std::string>{"CPU A (2 cores)"}));
  EXPECT_TRUE(data.runs[2].machines.empty());
  ReportOptions o;
  o.out_dir = root + "/report";
  WriteReport(data, o);
  const std::string summary = ReadFile(root + "/report/summary.md");
  EXPECT_NE(summary.find("- the runs' machines: CPU A (2 cores)/CPU B (8 cores); 1 run "
                         "unrecorded; this file made on "),
            std::string::npos)
      << summary;
  EXPECT_NE(summary.find(" · machine CPU A (2 cores)/CPU B (8 cores); 1 run unrecorded · commit "),
            std::string::npos)
      << summary;
  fs::remove_all(root);
}

TEST(ReportTest, ReportFromAPartialSetOfRunFolders) {
  const std::string root = FreshDir("report_partial");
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

// The Welch interval and the t quantile against scipy.stats (1.10): ttest_ind(equal_var=False)'s
// df and t.ppf(0.975, df).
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
  EXPECT_NEAR(b.lo, 5.870520374433476, 1e-7);  // scipy 1.10: t.ppf(0.975, df) = 2.494541214530
  EXPECT_NEAR(b.hi, 13.529479625566523, 1e-7);
  // two seeds against three: df 1.5426, where a table of whole df is 15% off
  const DifferenceInterval c = WelchDifference({3.1, 2.2}, {0.5, 0.9, 0.1});
  EXPECT_NEAR(c.df, 1.5426125669018123, 1e-9);
  EXPECT_NEAR(c.lo, -0.7782380192477945, 1e-7);
  EXPECT_NEAR(c.hi, 5.078238019247795, 1e-7);
  // quantiles and the CDF against scipy.stats.t, at whole and fractional df
  for (const auto& [df, q] : std::vector<std::pair<double, double>>{{1, 12.706204736432095},
                                                                    {1.3, 7.500529335167913},
                                                                    {4, 2.7764451051977987},
                                                                    {4.5, 2.6589123472044034},
                                                                    {30, 2.0422724563012373},
                                                                    {1e9, 1.959963986912325}})
    EXPECT_NEAR(TQuantile975(df), q, 1e-8 * q) << "df " << df;
  EXPECT_NEAR(StudentTCdf(-1.3, 2.5), 0.15024339463535397, 1e-12);
  EXPECT_NEAR(StudentTCdf(1.3, 2.5), 1 - 0.15024339463535397, 1e-12);
  EXPECT_DOUBLE_EQ(StudentTCdf(0, 3), 0.5);
  // identical values: a zero-width interval; one value or none: no interval
  const DifferenceInterval same = WelchDifference({2, 2, 2}, {2, 2, 2});
  EXPECT_EQ(same.lo, 0.0);
  EXPECT_EQ(same.hi, 0.0);
  EXPECT_TRUE(std::isnan(WelchDifference({1}, {1, 2}).lo));
  EXPECT_TRUE(std::isnan(WelchDifference({}, {1}).diff));
  // the t interval of one mean: {1, 2, 3}, sd 1, df 2, t = 4.3027
  const DifferenceInterval m = MeanInterval({1, 2, 3});
  EXPECT_DOUBLE_EQ(m.diff, 2.0);
  EXPECT_NEAR(m.hi - m.diff, 2.484137711843753, 1e-8);  // t.ppf(0.975, 2) / sqrt(3)
  EXPECT_NEAR(m.diff - m.lo, 2.484137711843753, 1e-8);
  EXPECT_TRUE(std::isnan(MeanInterval({5}).lo));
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
  const std::string dir = FreshDir("report_bad");
  // The same (task, method, seed) in two folders is ambiguous.
  MakeRun(dir + "/a/sac/seed-0", "SAC", 0, 2000, 2000, 1.0);
  MakeRun(dir + "/b/sac/seed-0", "SAC", 0, 1000, 2000, 1.0);
  EXPECT_THROW(LoadRunFolders(FindRunFolders({dir + "/a", dir + "/b"})), Error);
  EXPECT_EQ(LoadRunFolders(FindRunFolders({dir + "/a"})).runs.size(), 1u);
  WriteFileAtomic(dir + "/t.csv", "method,episode,step,x,y\n");
  EXPECT_THROW(ReadTrajectories(dir + "/t.csv"), Error);
  WriteFileAtomic(dir + "/t.csv", "method,episode,step,x,y,goal_x,goal_y\nSAC,0,zero,1,2,,\n");
  EXPECT_THROW(ReadTrajectories(dir + "/t.csv"), Error);
  WriteFileAtomic(dir + "/t.csv", "method,episode,step,x,y,goal_x,goal_y\n\"SAC,0,0,1,2,,\n");
  EXPECT_THROW(ReadTrajectories(dir + "/t.csv"), Error);  // a quoted field not closed
  WriteFileAtomic(dir + "/t.csv", "method,episode,step,x,y,goal_x,goal_y\n\"S,A\",0,0,1,2,,\n");
  EXPECT_EQ(ReadTrajectories(dir + "/t.csv").at(0).method, "S,A");
  ReportOptions o;
  o.out_dir = dir + "/out";
  EXPECT_THROW(WriteReport(ReportData{}, o), Error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace afb::reports
