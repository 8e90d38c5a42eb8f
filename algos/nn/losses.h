// Losses and the tanh-squashed Gaussian. Each returns the loss value and ADDS scale * dL/dpred
// into its gradient argument (skipped when that argument is empty).
#pragma once

#include <cmath>
#include <cstdint>

#include "algos/nn/param_store.h"

namespace afb::nn {

// L = mean over all elements of (pred - target)^2.   pred, target (D x N)
template <typename T>
T MseLoss(CMatRef<T> pred, CMatRef<T> target, MatRef<T> dpred, T scale = T(1)) {
  AFB_CHECK(pred.rows() == target.rows() && pred.cols() == target.cols(), "MseLoss shapes differ");
  const T inv_n = T(1) / T(pred.size());
  if (dpred.size()) dpred += (scale * T(2) * inv_n) * (pred - target);
  return (pred - target).squaredNorm() * inv_n;
}

// Masked L1: L = sum_{n: mask_n != 0} sum_d |pred - target| / (D * #valid).
// mask (1 x N) of 0/1; zero valid columns give L = 0. Gradient sign(pred - target), 0 at ties.
template <typename T>
T MaskedL1Loss(CMatRef<T> pred, CMatRef<T> target, CMatRef<T> mask, MatRef<T> dpred,
               T scale = T(1)) {
  AFB_CHECK(
      pred.rows() == target.rows() && pred.cols() == target.cols() && mask.cols() == pred.cols(),
      "MaskedL1Loss shapes differ");
  T valid = 0;
  for (Eigen::Index n = 0; n < mask.cols(); ++n) valid += mask(0, n) != T(0) ? T(1) : T(0);
  if (valid == T(0)) return T(0);
  const T inv = T(1) / (valid * T(pred.rows()));
  T sum = 0;
  for (Eigen::Index n = 0; n < pred.cols(); ++n) {
    if (mask(0, n) == T(0)) continue;
    for (Eigen::Index d = 0; d < pred.rows(); ++d) {
      const T e = pred(d, n) - target(d, n);
      sum += std::abs(e);
      if (dpred.size()) dpred(d, n) += scale * inv * T((e > 0) - (e < 0));
    }
  }
  return sum * inv;
}

// Softmax cross-entropy: L = mean over valid n of -log softmax(logits[:, n])[target[n]].
// logits (V x N); target[n] < 0 marks an ignored column.
template <typename T>
T SoftmaxCrossEntropyLoss(CMatRef<T> logits, const int32_t* target, MatRef<T> dlogits,
                          T scale = T(1)) {
  const Eigen::Index V = logits.rows(), N = logits.cols();
  int64_t valid = 0;
  for (Eigen::Index n = 0; n < N; ++n) {
    AFB_CHECK(target[n] < V, "class {} at column {} not below {}", target[n], n, V);
    valid += target[n] >= 0;
  }
  if (!valid) return T(0);
  const T inv = T(1) / T(valid);
  T sum = 0;
  for (Eigen::Index n = 0; n < N; ++n) {
    if (target[n] < 0) continue;
    const T mx = logits.col(n).maxCoeff();
    const T lse = mx + std::log((logits.col(n).array() - mx).exp().sum());
    sum += lse - logits(target[n], n);
    if (dlogits.size()) {
      dlogits.col(n).array() += scale * inv * (logits.col(n).array() - lse).exp();
      dlogits(target[n], n) -= scale * inv;
    }
  }
  return sum * inv;
}

// ---------------------------------------------------------------------------------------------
// Tanh-squashed diagonal Gaussian (SB3 SquashedDiagGaussianDistribution), reparameterised:
//   log_std = clamp(log_std_raw, -20, 2);  u = mean + exp(log_std) * eps;  a = tanh(u)
//   logp = sum_i [ -eps_i^2/2 - log_std_i - log(2 pi)/2 - log(1 - a_i^2 + 1e-6) ]
// (the Normal log-density of u, written with eps = (u - mean)/std).   All (A x N); logp (1 x N).
constexpr double kLogStdMin = -20.0;
constexpr double kLogStdMax = 2.0;

template <typename T>
struct SquashedGaussianCache {
  Mat<T> std;       // (A x N) exp(clamped log_std)
  Mat<T> action;    // (A x N) tanh(u)
  Mat<T> eps;       // (A x N) the noise used
  Mat<T> in_range;  // (A x N) 1 where log_std_raw is inside the clamp
  void Allocate(int A, int N) {
    std.resize(A, N);
    action.resize(A, N);
    eps.resize(A, N);
    in_range.resize(A, N);
  }
};

// mean, log_std_raw, eps (A x N) -> cache->action (A x N), logp (1 x N)
template <typename T>
void SquashedGaussianForward(CMatRef<T> mean, CMatRef<T> log_std_raw, CMatRef<T> eps,
                             SquashedGaussianCache<T>* c, MatRef<T> logp) {
  const Eigen::Index A = mean.rows(), N = mean.cols();
  const T half_log_2pi = T(0.91893853320467274178);
  c->eps = eps;
  for (Eigen::Index n = 0; n < N; ++n) {
    T lp = 0;
    for (Eigen::Index i = 0; i < A; ++i) {
      const T raw = log_std_raw(i, n);
      const T ls = std::min(std::max(raw, T(kLogStdMin)), T(kLogStdMax));
      c->in_range(i, n) = (raw >= T(kLogStdMin) && raw <= T(kLogStdMax)) ? T(1) : T(0);
      const T sd = std::exp(ls);
      const T a = std::tanh(mean(i, n) + sd * eps(i, n));
      c->std(i, n) = sd;
      c->action(i, n) = a;
      lp += T(-0.5) * eps(i, n) * eps(i, n) - ls - half_log_2pi - std::log(T(1) - a * a + T(1e-6));
    }
    logp(0, n) = lp;
  }
}

// dlogp (1 x N), daction (A x N, or empty) -> dmean += dL/dmean, dlog_std_raw += dL/dlog_std_raw
//   dL/du = dlogp * 2a(1 - a^2)/(1 - a^2 + 1e-6) + daction * (1 - a^2)
//   dL/dmean = dL/du;  dL/dlog_std = [in clamp] * (dL/du * std * eps - dlogp)
template <typename T>
void SquashedGaussianBackward(const SquashedGaussianCache<T>& c, CMatRef<T> dlogp,
                              CMatRef<T> daction, MatRef<T> dmean, MatRef<T> dlog_std_raw) {
  const Eigen::Index A = c.action.rows(), N = c.action.cols();
  for (Eigen::Index n = 0; n < N; ++n)
    for (Eigen::Index i = 0; i < A; ++i) {
      const T a = c.action(i, n), one_m = T(1) - a * a;
      T du = dlogp(0, n) * T(2) * a * one_m / (one_m + T(1e-6));
      if (daction.size()) du += daction(i, n) * one_m;
      dmean(i, n) += du;
      dlog_std_raw(i, n) += c.in_range(i, n) * (du * c.std(i, n) * c.eps(i, n) - dlogp(0, n));
    }
}

}  // namespace afb::nn
