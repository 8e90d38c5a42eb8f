#include "reports/aggregate.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace afb::reports
