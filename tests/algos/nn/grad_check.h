// Central-difference gradient checks (mlpack's idea: relative error |g - g^| / |g + g^|).
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "algos/nn/param_store.h"
#include "core/rng.h"

namespace afb::nn::testing {

using MatD = Mat<double>;

inline MatD RandomMat(int rows, int cols, Rng& rng, double scale = 1.0) {
  MatD m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = scale * rng.Normal();
  return m;
}

// Names element i of a buffer: "<what>[i]" plus the parameter name and (row, col) if known.
inline std::string NameIndex(const std::string& what, int64_t i, const ParamStore<double>* ps) {
  std::string s = what + "[" + std::to_string(i) + "]";
  if (ps)
    for (const auto& e : ps->entries())
      if (i >= e.slice.offset && i < e.slice.offset + e.slice.size()) {
        const int64_t k = i - e.slice.offset;
        s += " = " + e.name + "(" + std::to_string(k % e.slice.rows) + ", " +
             std::to_string(k / e.slice.rows) + ")";
      }
  return s;
}

// Compares analytic[0..n) with the central differences of loss() in buf[0..n).
inline void ExpectGradMatches(const std::string& what, double* buf, int64_t n,
                              const double* analytic, const std::function<double()>& loss,
                              const ParamStore<double>* ps = nullptr, double tol = 1e-6,
                              double h = 1e-5) {
  double diff2 = 0, sum2 = 0, worst = -1;
  int64_t worst_i = -1;
  double worst_a = 0, worst_n = 0;
  for (int64_t i = 0; i < n; ++i) {
    const double saved = buf[i];
    buf[i] = saved + h;
    const double lp = loss();
    buf[i] = saved - h;
    const double lm = loss();
    buf[i] = saved;
    const double num = (lp - lm) / (2 * h);
    const double d = analytic[i] - num;
    diff2 += d * d;
    sum2 += (analytic[i] + num) * (analytic[i] + num);
    const double rel = std::abs(d) / (std::abs(analytic[i]) + std::abs(num) + 1e-8);
    if (rel > worst) {
      worst = rel;
      worst_i = i;
      worst_a = analytic[i];
      worst_n = num;
    }
  }
  const double rel = sum2 > 0 ? std::sqrt(diff2) / std::sqrt(sum2) : std::sqrt(diff2);
  EXPECT_LT(rel, tol) << what << ": relative error " << rel << " over " << n << " elements; worst "
                      << NameIndex(what, worst_i, ps) << " analytic " << worst_a << " numeric "
                      << worst_n;
}

// sum(R .* y): the scalar whose gradient wrt y is R.
inline double Project(const MatD& r, const MatD& y) { return r.cwiseProduct(y).sum(); }

}  // namespace afb::nn::testing
