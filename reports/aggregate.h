// Aggregation across seeds: learning curves (mean ± std per eval step) and final scores
// (mean ± std, interquartile mean with a bootstrap confidence interval).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "reports/metric_sink.h"

namespace afb::reports {

struct CurvePoint {
  int64_t env_step = 0;
  double mean = 0, std = 0;
  int n = 0;  // seeds with a value at this step
};

struct Curve {
  std::string task, method;
  std::vector<CurvePoint> points;  // sorted by env_step
};

// One curve per (task, method) for `metric`, in order of first appearance.
std::vector<Curve> Curves(const std::vector<MetricRow>& rows, std::string_view metric);

struct FinalScore {
  std::string task, method;
  int seeds = 0;
  int64_t env_step = 0;  // the smallest last step over seeds
  double mean = 0, std = 0;
  double iqm = 0, iqm_lo = 0, iqm_hi = 0;  // 95% percentile-bootstrap CI over seeds
  std::vector<double> per_seed;
};

// Final score of each (task, method): per seed, the mean of its last `last_k` values of
// `metric`; then statistics across seeds.
std::vector<FinalScore> FinalScores(const std::vector<MetricRow>& rows, std::string_view metric,
                                    int last_k = 1, int bootstrap_samples = 2000,
                                    uint64_t bootstrap_seed = 0);

// Interquartile mean: mean after dropping floor(n/4) values at each end (scipy trim_mean 0.25).
double InterquartileMean(std::vector<double> values);

// Markdown table of final scores, one row per (task, method).
std::string FinalScoresMarkdown(const std::vector<FinalScore>& scores, std::string_view unit);

// SVG plot of curves (mean line, ±std band), one colour per method.
std::string CurvesSvg(const std::vector<Curve>& curves, std::string_view title,
                      std::string_view y_label);

}  // namespace afb::reports
