#include "reports/aggregate.h"

#include <gtest/gtest.h>

#include <cmath>

#include "reports/plots.h"

namespace afb::reports {
namespace {

std::vector<MetricRow> Rows() {
  std::vector<MetricRow> rows;
  // Seeds 0..3 of one method: value = seed + step / 1000.
  for (int seed = 0; seed < 4; ++seed)
    for (int step = 1000; step <= 3000; step += 1000)
      rows.push_back({"hopper-medium", "SAC", seed, step, "eval/score", seed + step / 1000.0, 0});
  rows.push_back({"hopper-medium", "AF-Guide", 0, 1000, "eval/score", 50, 0});
  rows.push_back({"hopper-medium", "SAC", 0, 1000, "train/loss", 99, 0});
  return rows;
}

TEST(AggregateTest, CurvesAverageOverSeedsPerStep) {
  const auto curves = Curves(Rows(), "eval/score");
  ASSERT_EQ(curves.size(), 2u);
  EXPECT_EQ(curves[0].method, "SAC");
  ASSERT_EQ(curves[0].points.size(), 3u);
  EXPECT_EQ(curves[0].points[1].env_step, 2000);
  EXPECT_DOUBLE_EQ(curves[0].points[1].mean, 1.5 + 2.0);  // mean seed 1.5
  EXPECT_NEAR(curves[0].points[1].std, 1.2909944, 1e-6);  // sample std of 0..3
  EXPECT_EQ(curves[0].points[1].n, 4);
}

TEST(AggregateTest, FinalScoresUseTheLastEvaluationsOfEachSeed) {
  const auto finals = FinalScores(Rows(), "eval/score", /*last_k=*/2);
  ASSERT_EQ(finals.size(), 2u);
  const FinalScore& f = finals[0];
  EXPECT_EQ(f.seeds, 4);
  EXPECT_EQ(f.env_step, 3000);
  // Per seed: mean of steps 2000 and 3000 = seed + 2.5.
  EXPECT_DOUBLE_EQ(f.per_seed[0], 2.5);
  EXPECT_DOUBLE_EQ(f.mean, 4.0);
  // IQM of {2.5, 3.5, 4.5, 5.5} drops one at each end.
  EXPECT_DOUBLE_EQ(f.iqm, 4.0);
  EXPECT_LE(f.iqm_lo, f.iqm);
  EXPECT_GE(f.iqm_hi, f.iqm);
  EXPECT_GE(f.iqm_lo, 2.5);
  EXPECT_LE(f.iqm_hi, 5.5);
  const std::string md = FinalScoresMarkdown(finals, "score");
  EXPECT_NE(md.find("| hopper-medium | SAC | 4 | 3000 | 4.0 ± 1.3 |"), std::string::npos) << md;
}

TEST(AggregateTest, InterquartileMeanMatchesTrimMean) {
  EXPECT_DOUBLE_EQ(InterquartileMean({1, 2, 3}), 2.0);
  EXPECT_DOUBLE_EQ(InterquartileMean({100, 1, 2, 3, 4, 5, 6, -100}), 3.5);
}

TEST(AggregateTest, SvgHasOneLinePerMethod) {
  const std::string svg = CurvesSvg(Curves(Rows(), "eval/score"), "hopper", "score");
  size_t lines = 0;
  for (size_t p = svg.find("<polyline"); p != std::string::npos; p = svg.find("<polyline", p + 1))
    ++lines;
  EXPECT_EQ(lines, 2u);
  EXPECT_NE(svg.find("AF-Guide"), std::string::npos);
}

TEST(AggregateTest, SvgTextIsEscaped) {
  // a title (afbench report --title) or a label may hold XML's special characters
  const std::string svg = CurvesSvg(Curves(Rows(), "eval/score"), "a & b <c>", "score");
  EXPECT_NE(svg.find(">a &amp; b &lt;c&gt;</text>"), std::string::npos) << svg;
  EXPECT_EQ(svg.find("<c>"), std::string::npos);
  const std::string maze =
      TrajectoriesSvg("maze2d-umaze", "t", {{"x <y> & z", -1, {}}}, "caption & more");
  EXPECT_NE(maze.find("x &lt;y&gt; &amp; z"), std::string::npos) << maze;
  EXPECT_NE(maze.find("caption &amp; more"), std::string::npos) << maze;
}

// Expected values from scipy 1.10: scipy.stats.trim_mean(x, 0.25), which drops int(0.25 n) values
// at each end (a quarter of n rounded down, so 1.25 to 1.75 runs cut means 1), and numpy.median.
TEST(AggregateTest, InterquartileMeanCutsAWholeNumberOfRunsAsScipyDoes) {
  struct Case {
    std::vector<double> x;
    double trim_mean, median;
  };
  const Case cases[] = {
      {{4, 1, 9}, 4.666666666666667, 4.0},                              // n 3: cut 0
      {{5, 1, 4, 2, 100}, 3.6666666666666665, 4.0},                     // n 5: 1.25 -> 1
      {{7, 3, 1, 10, 2, 9}, 5.25, 5.0},                                 // n 6: 1.5 -> 1
      {{8, 1, 6, 3, 50, 2, 7}, 5.2, 6.0},                               // n 7: 1.75 -> 1
      {{9, 2, 8, 4, 1, 30, 6, 3, 5}, 5.2, 5.0},                         // n 9: 2.25 -> 2
      {{0.5, 12, 3, 8, 1, 40, 6, 2, 9, 4, 7}, 5.571428571428571, 6.0},  // n 11: 2.75 -> 2
  };
  for (const Case& c : cases) {
    EXPECT_NEAR(InterquartileMean(c.x), c.trim_mean, 1e-12) << c.x.size() << " values";
    EXPECT_DOUBLE_EQ(Median(c.x), c.median) << c.x.size() << " values";
  }
  EXPECT_TRUE(std::isnan(Median({})));
  // Pooled over strata: trim_mean of [1.5, 9, 4, 3, 12, 0, 7] (n 7, cut 1) = 4.9, median 4,
  // mean 5.2142857...
  const PooledEstimates p = StratifiedEstimates({{1.5, 9, 4}, {3, 12, 0, 7}}, {}, 0, 0);
  EXPECT_NEAR(p.iqm.value, 4.9, 1e-12);
  EXPECT_DOUBLE_EQ(p.median.value, 4.0);
  EXPECT_NEAR(p.mean.value, 5.214285714285714, 1e-12);
  EXPECT_EQ(p.iqm.lo, p.iqm.value);  // no resamples: no width
  EXPECT_EQ(p.iqm.hi, p.iqm.value);
}

// Each resample redraws a task's runs from that task alone, as many as it has.
TEST(AggregateTest, StratifiedResamplesDrawWithinEachTask) {
  int count = 0;
  ForEachStratifiedResample({{7, 7, 7}, {0, 10}}, 300, 5, [&](const std::vector<double>& r) {
    ++count;
    ASSERT_EQ(r.size(), 5u);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(r[i], 7.0);
    for (int i = 3; i < 5; ++i) EXPECT_TRUE(r[i] == 0.0 || r[i] == 10.0) << r[i];
  });
  EXPECT_EQ(count, 300);
  // So the mean can only be (21 + 0, 10 or 20) / 5, and its interval ends are among those.
  const PooledEstimates m = StratifiedEstimates({{7, 7, 7}, {0, 10}}, {}, 2000, 5);
  for (double end : {m.mean.lo, m.mean.hi})
    EXPECT_TRUE(std::abs(end - 4.2) < 1e-12 || std::abs(end - 6.2) < 1e-12 ||
                std::abs(end - 8.2) < 1e-12)
        << end;
  EXPECT_LT(m.mean.lo, m.mean.hi);
  // Tasks whose runs are all equal add no width: every resample is the data itself, though an
  // unstratified bootstrap over the pooled eight runs would move all three statistics.
  const PooledEstimates f =
      StratifiedEstimates({{0, 0, 0}, {10, 10, 10, 10, 10}}, {-1, 0, 5, 10}, 2000, 1);
  for (const Estimate& e : {f.iqm, f.mean, f.median}) {
    EXPECT_EQ(e.lo, e.value);
    EXPECT_EQ(e.hi, e.value);
  }
  EXPECT_DOUBLE_EQ(f.mean.value, 50.0 / 8);
  ASSERT_EQ(f.profile.size(), 4u);
  for (const ProfilePoint& p : f.profile) {
    EXPECT_EQ(p.fraction.lo, p.fraction.value) << p.tau;
    EXPECT_EQ(p.fraction.hi, p.fraction.value) << p.tau;
  }
  EXPECT_DOUBLE_EQ(f.profile[1].fraction.value, 5.0 / 8);  // score > 0: the five 10s
}

TEST(AggregateTest, StratifiedEstimatesAreTheSameForTheSameSeed) {
  const std::vector<std::vector<double>> strata = {{1, 4, 2, 8}, {30, 10, 20}, {5, 6}};
  const std::vector<double> taus = {0, 3, 7, 15, 40};
  const PooledEstimates a = StratifiedEstimates(strata, taus, 2000, 11);
  const PooledEstimates b = StratifiedEstimates(strata, taus, 2000, 11);
  const PooledEstimates c = StratifiedEstimates(strata, taus, 2000, 12);
  auto same = [](const PooledEstimates& x, const PooledEstimates& y) {
    bool eq = x.iqm.lo == y.iqm.lo && x.iqm.hi == y.iqm.hi && x.mean.lo == y.mean.lo &&
              x.mean.hi == y.mean.hi && x.median.lo == y.median.lo && x.median.hi == y.median.hi;
    for (size_t t = 0; t < x.profile.size(); ++t)
      eq = eq && x.profile[t].fraction.lo == y.profile[t].fraction.lo &&
           x.profile[t].fraction.hi == y.profile[t].fraction.hi;
    return eq;
  };
  EXPECT_TRUE(same(a, b));
  EXPECT_FALSE(same(a, c));  // another seed, other resamples
  EXPECT_EQ(a.iqm.value, c.iqm.value);
  // The IQM interval is StratifiedBootstrapIqm's for the same seed: the same resamples.
  const IqmInterval iqm = StratifiedBootstrapIqm(strata, 2000, 11);
  EXPECT_EQ(a.iqm.value, iqm.iqm);
  EXPECT_EQ(a.iqm.lo, iqm.lo);
  EXPECT_EQ(a.iqm.hi, iqm.hi);
  EXPECT_LE(a.iqm.lo, a.iqm.value);
  EXPECT_GE(a.iqm.hi, a.iqm.value);
}

// The profile: the fraction of pooled runs scoring strictly above tau.
TEST(AggregateTest, PerformanceProfileFallsFromOneToZero) {
  const std::vector<std::vector<double>> strata = {{3, 9, 1, 6}, {2, 2, 8}, {5, 7}};
  std::vector<double> taus;
  for (double t = -2; t <= 12; t += 0.25) taus.push_back(t);
  const PooledEstimates p = StratifiedEstimates(strata, taus, 2000, 3);
  ASSERT_EQ(p.profile.size(), taus.size());
  for (size_t t = 0; t < taus.size(); ++t) {
    const ProfilePoint& q = p.profile[t];
    EXPECT_EQ(q.tau, taus[t]);
    if (q.tau < 1) {  // below the lowest run
      EXPECT_EQ(q.fraction.value, 1.0) << q.tau;
    }
    if (q.tau >= 9) {  // at or above the highest
      EXPECT_EQ(q.fraction.value, 0.0) << q.tau;
    }
    if (q.tau < 1 || q.tau >= 9) {  // every resample holds these runs' values only
      EXPECT_EQ(q.fraction.lo, q.fraction.value) << q.tau;
      EXPECT_EQ(q.fraction.hi, q.fraction.value) << q.tau;
    }
    EXPECT_LE(q.fraction.lo, q.fraction.hi) << q.tau;
    if (t == 0) continue;
    const ProfilePoint& prev = p.profile[t - 1];  // non-increasing, band included
    EXPECT_LE(q.fraction.value, prev.fraction.value) << q.tau;
    EXPECT_LE(q.fraction.lo, prev.fraction.lo) << q.tau;
    EXPECT_LE(q.fraction.hi, prev.fraction.hi) << q.tau;
  }
  // Strictly above: at tau 2 the two 2s no longer count, 6 of 9 runs remain.
  EXPECT_DOUBLE_EQ(FractionAbove({1, 2, 2, 3, 5, 6, 7, 8, 9}, 2.0), 6.0 / 9);
  EXPECT_DOUBLE_EQ(FractionAbove({1, 2, 2, 3, 5, 6, 7, 8, 9}, 1.999), 8.0 / 9);
  EXPECT_DOUBLE_EQ(FractionAbove({1, 2, 2, 3, 5, 6, 7, 8, 9}, 9.0), 0.0);
  EXPECT_TRUE(std::isnan(FractionAbove({}, 0)));
}

}  // namespace
}  // namespace afb::reports
