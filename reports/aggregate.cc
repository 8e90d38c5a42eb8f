#include "reports/aggregate.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <tuple>

#include "core/error.h"
#include "core/rng.h"

namespace afb::reports {
namespace {

const char* const kPaperOrder[] = {"SAC", "AF-Guide", "AF-Guide[SAC]", "AF-Guide[Imi]",
                                   "AF-Guide[TT]"};

// Sample standard deviation (n − 1); 0 for a single value.
double Std(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / (v.size() - 1));
}

using Key = std::pair<std::string, std::string>;

// (task, method) keys in order of first appearance.
std::vector<Key> KeysInOrder(const std::vector<MetricRow>& rows, std::string_view metric) {
  std::vector<Key> keys;
  for (const MetricRow& r : rows) {
    if (r.metric != metric) continue;
    Key k{r.task, r.method};
    if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
  }
  return keys;
}

// One (task, method)'s values of `metric`: seed -> env step -> value (a later row wins).
std::map<int, std::map<int64_t, double>> SeriesBySeed(const std::vector<MetricRow>& rows,
                                                      std::string_view metric, const Key& k) {
  std::map<int, std::map<int64_t, double>> by_seed;
  for (const MetricRow& r : rows)
    if (r.metric == metric && r.task == k.first && r.method == k.second)
      by_seed[r.seed][r.env_step] = r.value;
  return by_seed;
}

}  // namespace

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / v.size();
}

double InterquartileMean(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t cut = v.size() / 4;
  return Mean(std::vector<double>(v.begin() + cut, v.end() - cut));
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t mid = v.size() / 2;
  return v.size() % 2 == 1 ? v[mid] : 0.5 * (v[mid - 1] + v[mid]);
}

double FractionAbove(const std::vector<double>& sorted, double tau) {
  if (sorted.empty()) return NAN;
  const auto first_above = std::upper_bound(sorted.begin(), sorted.end(), tau);
  return static_cast<double>(sorted.end() - first_above) / static_cast<double>(sorted.size());
}

std::pair<double, double> PercentileInterval95(std::vector<double> v) {
  AFB_CHECK(!v.empty(), "percentile interval of no values");
  std::sort(v.begin(), v.end());
  return {v[static_cast<size_t>(0.025 * (v.size() - 1))],
          v[static_cast<size_t>(0.975 * (v.size() - 1))]};
}

void ForEachStratifiedResample(const std::vector<std::vector<double>>& strata, int samples,
                               uint64_t seed,
                               const std::function<void(const std::vector<double>&)>& visit) {
  size_t n = 0;
  for (const auto& s : strata) n += s.size();
  Rng rng(SeedFor(seed, "stratified-bootstrap"));
  std::vector<double> sample(n);
  for (int b = 0; b < samples; ++b) {
    size_t k = 0;
    for (const auto& s : strata)  // resample within each stratum
      for (size_t i = 0; i < s.size(); ++i) sample[k++] = s[rng.UniformInt(s.size())];
    visit(sample);
  }
}

IqmResamples StratifiedIqmResamples(const std::vector<std::vector<double>>& strata, int samples,
                                    uint64_t seed) {
  IqmResamples out;
  std::vector<double> pooled;
  for (const auto& s : strata) pooled.insert(pooled.end(), s.begin(), s.end());
  out.iqm = InterquartileMean(pooled);
  if (pooled.empty() || samples <= 0) return out;
  out.resamples.reserve(samples);
  ForEachStratifiedResample(strata, samples, seed, [&](const std::vector<double>& sample) {
    out.resamples.push_back(InterquartileMean(sample));
  });
  return out;
}

IqmInterval StratifiedBootstrapIqm(const std::vector<std::vector<double>>& strata, int samples,
                                   uint64_t seed) {
  IqmResamples r = StratifiedIqmResamples(strata, samples, seed);
  IqmInterval out{.iqm = r.iqm, .lo = r.iqm, .hi = r.iqm};
  if (!r.resamples.empty()) std::tie(out.lo, out.hi) = PercentileInterval95(std::move(r.resamples));
  return out;
}

PooledEstimates StratifiedEstimates(const std::vector<std::vector<double>>& strata,
                                    const std::vector<double>& taus, int samples, uint64_t seed) {
  std::vector<double> pooled;
  for (const auto& s : strata) pooled.insert(pooled.end(), s.begin(), s.end());
  std::sort(pooled.begin(), pooled.end());
  // The statistics of one (sorted) set of values, in a fixed order: IQM, mean, median, then the
  // profile's fractions.
  auto statistics = [&](const std::vector<double>& sorted) {
    std::vector<double> out = {InterquartileMean(sorted), Mean(sorted), Median(sorted)};
    for (double tau : taus) out.push_back(FractionAbove(sorted, tau));
    return out;
  };
  const std::vector<double> values = statistics(pooled);
  std::vector<Estimate> est(values.size());
  for (size_t i = 0; i < values.size(); ++i) est[i] = {values[i], values[i], values[i]};
  if (!pooled.empty() && samples > 0) {
    std::vector<std::vector<double>> boots(values.size());  // statistic -> one per resample
    for (auto& b : boots) b.reserve(samples);
    std::vector<double> sorted;
    ForEachStratifiedResample(strata, samples, seed, [&](const std::vector<double>& sample) {
      sorted = sample;
      std::sort(sorted.begin(), sorted.end());
      const std::vector<double> v = statistics(sorted);
      for (size_t i = 0; i < v.size(); ++i) boots[i].push_back(v[i]);
    });
    for (size_t i = 0; i < values.size(); ++i)
      std::tie(est[i].lo, est[i].hi) = PercentileInterval95(std::move(boots[i]));
  }
  PooledEstimates out;
  out.iqm = est[0];
  out.mean = est[1];
  out.median = est[2];
  for (size_t t = 0; t < taus.size(); ++t) out.profile.push_back({taus[t], est[3 + t]});
  return out;
}

namespace {

// The continued fraction of the regularized incomplete beta function I_x(a, b), evaluated by the
// modified Lentz method; converges fast for x < (a + 1) / (a + b + 2).
double BetaContinuedFraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300, kEps = 1e-15;
  auto floor_tiny = [](double v) { return std::abs(v) < kTiny ? kTiny : v; };
  double c = 1, d = 1 / floor_tiny(1 - (a + b) * x / (a + 1));
  double h = d;
  for (int m = 1; m <= 300; ++m) {
    // the even and then the odd term of the fraction
    for (const double coef : {m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
                              -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))}) {
      d = 1 / floor_tiny(1 + coef * d);
      c = floor_tiny(1 + coef / c);
      h *= d * c;
    }
    if (std::abs(d * c - 1) < kEps) break;
  }
  return h;
}

// The regularized incomplete beta function I_x(a, b) for a, b > 0 and x in [0, 1].
double RegularizedBeta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                                a * std::log(x) + b * std::log1p(-x));
  if (x < (a + 1) / (a + b + 2)) return front * BetaContinuedFraction(a, b, x) / a;
  // otherwise by the symmetry I_x(a, b) = 1 - I_{1-x}(b, a)
  return 1 - front * BetaContinuedFraction(b, a, 1 - x) / b;
}

}  // namespace

double StudentTCdf(double t, double df) {
  AFB_CHECK(df > 0, "t distribution: df {} must be positive", df);
  const double tail = 0.5 * RegularizedBeta(df / 2, 0.5, df / (df + t * t));  // P(T > |t|)
  return t >= 0 ? 1 - tail : tail;
}

double TQuantile975(double df) {
  AFB_CHECK(df > 0, "t quantile: df {} must be positive", df);
  // Bracket the root of StudentTCdf(q) = 0.975 above the normal quantile, then bisect.
  double lo = 1.959963984540054, hi = 2 * lo;
  while (StudentTCdf(hi, df) < 0.975) {
    lo = hi;
    hi *= 2;
  }
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (StudentTCdf(mid, df) < 0.975 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

DifferenceInterval WelchDifference(const std::vector<double>& a, const std::vector<double>& b) {
  DifferenceInterval out;
  if (a.empty() || b.empty()) {
    out.diff = out.lo = out.hi = out.df = NAN;
    return out;
  }
  out.diff = Mean(a) - Mean(b);
  if (a.size() < 2 || b.size() < 2) {
    out.lo = out.hi = out.df = NAN;
    return out;
  }
  const double va = Std(a) * Std(a) / a.size(), vb = Std(b) * Std(b) / b.size();
  const double se = std::sqrt(va + vb);
  if (se == 0) {
    out.lo = out.hi = out.diff;
    out.df = double(a.size() + b.size() - 2);
    return out;
  }
  out.df =
      (va + vb) * (va + vb) / (va * va / double(a.size() - 1) + vb * vb / double(b.size() - 1));
  const double half = TQuantile975(out.df) * se;
  out.lo = out.diff - half;
  out.hi = out.diff + half;
  return out;
}

DifferenceInterval MeanInterval(const std::vector<double>& a) {
  DifferenceInterval out;
  out.diff = Mean(a);
  if (a.size() < 2) {
    out.lo = out.hi = out.df = NAN;
    return out;
  }
  out.df = double(a.size() - 1);
  const double half = TQuantile975(out.df) * Std(a) / std::sqrt(double(a.size()));
  out.lo = out.diff - half;
  out.hi = out.diff + half;
  return out;
}

SeedStat Summarize(std::vector<double> per_seed, int bootstrap_samples, uint64_t bootstrap_seed) {
  SeedStat s;
  s.per_seed = std::move(per_seed);
  s.mean = Mean(s.per_seed);
  s.std = Std(s.per_seed);
  const IqmInterval iqm = StratifiedBootstrapIqm({s.per_seed}, bootstrap_samples, bootstrap_seed);
  s.iqm = iqm.iqm;
  s.iqm_lo = iqm.lo;
  s.iqm_hi = iqm.hi;
  return s;
}

double NormalizedAuc(const std::vector<std::pair<int64_t, double>>& points) {
  if (points.empty()) return NAN;
  if (points.size() == 1 || points.back().first == points.front().first)
    return points.back().second;
  double area = 0;
  for (size_t i = 1; i < points.size(); ++i)
    area += 0.5 * (points[i].second + points[i - 1].second) *
            static_cast<double>(points[i].first - points[i - 1].first);
  return area / static_cast<double>(points.back().first - points.front().first);
}

std::vector<MethodSummary> Summaries(const std::vector<MetricRow>& rows, std::string_view metric,
                                     int last_k, int bootstrap_samples, uint64_t bootstrap_seed) {
  std::vector<MethodSummary> out;
  for (const Key& k : KeysInOrder(rows, metric)) {
    const auto by_seed = SeriesBySeed(rows, metric, k);
    MethodSummary m;
    m.task = k.first;
    m.method = k.second;
    m.env_step = std::numeric_limits<int64_t>::max();
    std::vector<double> finals, bests, aucs;
    for (const auto& [seed, series] : by_seed) {
      m.seeds.push_back(seed);
      m.env_step = std::min(m.env_step, series.rbegin()->first);
      std::vector<double> tail;
      for (auto it = series.rbegin(); it != series.rend() && static_cast<int>(tail.size()) < last_k;
           ++it)
        tail.push_back(it->second);
      finals.push_back(Mean(tail));
      double best = -std::numeric_limits<double>::infinity();
      for (const auto& [step, v] : series) best = std::max(best, v);
      bests.push_back(best);
      aucs.push_back(NormalizedAuc({series.begin(), series.end()}));
    }
    const uint64_t seed = SeedFor(bootstrap_seed, k.first + "/" + k.second);
    m.final_value = Summarize(finals, bootstrap_samples, SeedFor(seed, "final"));
    m.best = Summarize(bests, bootstrap_samples, SeedFor(seed, "best"));
    m.auc = Summarize(aucs, bootstrap_samples, SeedFor(seed, "auc"));
    out.push_back(std::move(m));
  }
  return out;
}

std::vector<Curve> Curves(const std::vector<MetricRow>& rows, std::string_view metric) {
  std::vector<Curve> out;
  for (const Key& k : KeysInOrder(rows, metric)) {
    std::map<int64_t, std::map<int, double>> by_step;  // step -> seed -> value (last wins)
    for (const MetricRow& r : rows)
      if (r.metric == metric && r.task == k.first && r.method == k.second)
        by_step[r.env_step][r.seed] = r.value;
    Curve c{k.first, k.second, {}};
    for (const auto& [step, seeds] : by_step) {
      std::vector<double> v;
      for (const auto& [seed, value] : seeds) v.push_back(value);
      c.points.push_back({step, Mean(v), Std(v), static_cast<int>(v.size())});
    }
    out.push_back(std::move(c));
  }
  return out;
}

std::vector<FinalScore> FinalScores(const std::vector<MetricRow>& rows, std::string_view metric,
                                    int last_k, int bootstrap_samples, uint64_t bootstrap_seed) {
  std::vector<FinalScore> out;
  for (const Key& k : KeysInOrder(rows, metric)) {
    const auto by_seed = SeriesBySeed(rows, metric, k);
    FinalScore f;
    f.task = k.first;
    f.method = k.second;
    f.env_step = std::numeric_limits<int64_t>::max();
    for (const auto& [seed, series] : by_seed) {
      std::vector<double> tail;
      for (auto it = series.rbegin(); it != series.rend() && static_cast<int>(tail.size()) < last_k;
           ++it)
        tail.push_back(it->second);
      f.per_seed.push_back(Mean(tail));
      f.env_step = std::min(f.env_step, series.rbegin()->first);
    }
    f.seeds = static_cast<int>(f.per_seed.size());
    f.mean = Mean(f.per_seed);
    f.std = Std(f.per_seed);
    f.iqm = InterquartileMean(f.per_seed);
    // Percentile bootstrap over seeds.
    Rng rng(SeedFor(bootstrap_seed, k.first + "/" + k.second));
    std::vector<double> boots;
    boots.reserve(bootstrap_samples);
    std::vector<double> sample(f.per_seed.size());
    for (int b = 0; b < bootstrap_samples; ++b) {
      for (double& x : sample) x = f.per_seed[rng.UniformInt(f.per_seed.size())];
      boots.push_back(InterquartileMean(sample));
    }
    std::sort(boots.begin(), boots.end());
    if (!boots.empty()) {
      f.iqm_lo = boots[static_cast<size_t>(0.025 * (boots.size() - 1))];
      f.iqm_hi = boots[static_cast<size_t>(0.975 * (boots.size() - 1))];
    }
    out.push_back(std::move(f));
  }
  return out;
}

std::string FinalScoresMarkdown(const std::vector<FinalScore>& scores, std::string_view unit) {
  std::string s = fmt::format(
      "| task | method | seeds | env steps | {} mean ± std | IQM [95% CI] | per seed |\n", unit);
  s += "|---|---|---|---|---|---|---|\n";
  for (const FinalScore& f : scores) {
    std::string per;
    for (double x : f.per_seed) per += fmt::format("{}{:.1f}", per.empty() ? "" : ", ", x);
    s += fmt::format("| {} | {} | {} | {} | {:.1f} ± {:.1f} | {:.1f} [{:.1f}, {:.1f}] | {} |\n",
                     f.task, f.method, f.seeds, f.env_step, f.mean, f.std, f.iqm, f.iqm_lo,
                     f.iqm_hi, per);
  }
  return s;
}

int MethodRank(const std::string& method) {
  for (int i = 0; i < 5; ++i)
    if (method == kPaperOrder[i]) return i;
  return 5;
}

const char* MethodColor(const std::string& method) {
  static const char* kColors[] = {"#7f7f7f", "#d62728", "#1f77b4", "#2ca02c", "#9467bd"};
  const int rank = MethodRank(method);
  if (rank < 5) return kColors[rank];
  static const char* kOthers[] = {"#ff7f0e", "#8c564b", "#e377c2", "#17becf"};
  return kOthers[std::hash<std::string>{}(method) % 4];
}

}  // namespace afb::reports
