// Aggregation across seeds and tasks: learning curves (mean ± std per eval step), final scores
// (mean ± std, interquartile mean with a bootstrap confidence interval), and the statistics of
// runs pooled over tasks with stratified bootstrap intervals.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <utility>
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
  std::string legend_note{};       // a line under the method in the plot's legend, or empty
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

// Mean of the values; NaN for none.
double Mean(const std::vector<double>& values);

// Interquartile mean: mean after dropping floor(n/4) values at each end (scipy trim_mean 0.25).
double InterquartileMean(std::vector<double> values);

// IQM of the pooled values and its 95% stratified percentile-bootstrap interval (rliable's
// protocol): each stratum (a task's per-seed values) is resampled with replacement on its own,
// the resamples are pooled and their IQM taken, `samples` times.
struct IqmInterval {
  double iqm = 0, lo = 0, hi = 0;
};
IqmInterval StratifiedBootstrapIqm(const std::vector<std::vector<double>>& strata, int samples,
                                   uint64_t seed);
// The IQM of the pooled values and the IQM of each of `samples` stratified resamples
// (ForEachStratifiedResample), in draw order; no resamples when there are no values.
// StratifiedBootstrapIqm's interval is theirs; two of them, resample by resample, give the
// interval of a difference of IQMs.
struct IqmResamples {
  double iqm = 0;
  std::vector<double> resamples;
};
IqmResamples StratifiedIqmResamples(const std::vector<std::vector<double>>& strata, int samples,
                                    uint64_t seed);

// Median: the middle value, or the mean of the middle two for an even count; NaN for none.
double Median(std::vector<double> values);

// Fraction of `sorted` (ascending) strictly above `tau`; NaN for none.
double FractionAbove(const std::vector<double>& sorted, double tau);

// The 95% percentile interval of bootstrap statistics: their order statistics at
// floor(0.025 (n - 1)) and floor(0.975 (n - 1)). `values` must not be empty.
std::pair<double, double> PercentileInterval95(std::vector<double> values);

// Calls `visit` with each of `samples` stratified resamples of `strata`: every stratum's values
// drawn with replacement from that stratum alone, as many as it holds, pooled in stratum order.
// The draws depend on `seed` and the strata's sizes alone.
void ForEachStratifiedResample(const std::vector<std::vector<double>>& strata, int samples,
                               uint64_t seed,
                               const std::function<void(const std::vector<double>&)>& visit);

// A statistic and its 95% interval.
struct Estimate {
  double value = 0, lo = 0, hi = 0;
};
// A performance profile at one threshold: the fraction of runs scoring above `tau`.
struct ProfilePoint {
  double tau = 0;
  Estimate fraction;
};
// Statistics of the values of all strata pooled (a stratum: one task's per-run scores): IQM,
// mean, median and the performance profile at `taus`, each with its 95% percentile interval over
// the same `samples` stratified resamples (ForEachStratifiedResample). Without resamples an
// interval is the value itself; without values every number is NaN.
struct PooledEstimates {
  Estimate iqm, mean, median;
  std::vector<ProfilePoint> profile;  // one point per tau, in the order given
};
PooledEstimates StratifiedEstimates(const std::vector<std::vector<double>>& strata,
                                    const std::vector<double>& taus, int samples, uint64_t seed);

// Difference of means a - b with its 95% Welch t interval (honest at the 3 to 5 seeds a study
// has, where a percentile bootstrap is too narrow): se = sqrt(var_a / n_a + var_b / n_b) with
// sample variances, df by Welch-Satterthwaite. diff is NaN when a group is empty; lo and hi are
// NaN when a group has fewer than 2 values; identical values give a zero-width interval.
struct DifferenceInterval {
  double diff = 0, lo = 0, hi = 0;
  double df = 0;  // Welch-Satterthwaite degrees of freedom
};
DifferenceInterval WelchDifference(const std::vector<double>& a, const std::vector<double>& b);
// The mean of `a` with its 95% Student t interval (n - 1 degrees of freedom), in the same shape:
// diff is the mean; lo and hi are NaN for fewer than 2 values.
DifferenceInterval MeanInterval(const std::vector<double>& a);

// The Student t distribution with df > 0 degrees of freedom (fractional df allowed, as Welch's
// are): its CDF at t, from the regularized incomplete beta function, and its 0.975 quantile,
// the root of StudentTCdf(q, df) = 0.975 by bisection (within 1e-8 of scipy's t.ppf, relative).
double StudentTCdf(double t, double df);
double TQuantile975(double df);

// One per-seed quantity summarised across seeds.
struct SeedStat {
  std::vector<double> per_seed;  // in seed order
  double mean = 0, std = 0;      // sample std (n - 1; 0 for one seed)
  double iqm = 0, iqm_lo = 0, iqm_hi = 0;
};
SeedStat Summarize(std::vector<double> per_seed, int bootstrap_samples, uint64_t bootstrap_seed);

// Area under one seed's learning curve, normalised by its step span: the trapezoid integral over
// the (env_step, value) points divided by (last step - first step), i.e. the curve's time
// average in the metric's own unit. One point gives its value; none gives NaN.
double NormalizedAuc(const std::vector<std::pair<int64_t, double>>& points);

// Per (task, method): final (mean of each seed's last `last_k` values), best so far (each
// seed's maximum) and area under the curve, each across seeds.
struct MethodSummary {
  std::string task, method;
  std::vector<int> seeds;
  int64_t env_step = 0;  // the smallest last step over seeds
  SeedStat final_value, best, auc;
};
std::vector<MethodSummary> Summaries(const std::vector<MetricRow>& rows, std::string_view metric,
                                     int last_k, int bootstrap_samples = 2000,
                                     uint64_t bootstrap_seed = 0);

// Markdown table of final scores, one row per (task, method).
std::string FinalScoresMarkdown(const std::vector<FinalScore>& scores, std::string_view unit);

// Paper order for method names (SAC, AF-Guide, AF-Guide[SAC], AF-Guide[Imi], AF-Guide[TT]),
// unknown names after them.
int MethodRank(const std::string& method);
// The fixed colour of a method in every plot.
const char* MethodColor(const std::string& method);

}  // namespace afb::reports
