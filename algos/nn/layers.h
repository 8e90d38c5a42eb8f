// Layers as Forward/Backward pairs over column-major batches (columns = samples).
//
// Conventions (ARCHITECTURE.md "Layers"):
// - Forward(params, x, [cache,] y) writes y; Backward(params, x, [cache,] dy, dx, grads) ADDS
//   into dx and into the parameter gradients. Zeroing is one ParamStore::ZeroGrad() per step.
// - dx may be NoInputGrad<T>() (empty) when the input gradient is not needed; grads may be
//   nullptr when parameter gradients are not needed (the critic in SAC's actor loss).
// - Caches are caller-owned, so one network can run several forwards at once.
// - Shapes: N samples (or B*T tokens), C channels; (C x N) means C rows, N columns.
#pragma once

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>

#include "algos/nn/gemm.h"
#include "algos/nn/param_store.h"
#include "core/error.h"
#include "core/rng.h"

namespace afb::nn {

// ---------------------------------------------------------------------------------------------
// Linear: y = W x + b, W (out x in), b (out x 1). PyTorch's layout: W[o, i] is weight[o][i].
template <typename T>
class Linear {
 public:
  Linear() = default;
  Linear(ParamStore<T>* ps, const std::string& name, int in, int out, bool bias = true)
      : in_(in), out_(out), has_bias_(bias) {
    w_ = ps->Add(name + ".weight", out, in);
    if (bias) b_ = ps->Add(name + ".bias", out, 1);
  }

  // PyTorch default: kaiming_uniform(a = sqrt(5)) = U(+-1/sqrt(in)) for W, U(+-1/sqrt(in)) for b.
  void Init(ParamStore<T>* ps, Rng& rng) const {
    const double bound = 1.0 / std::sqrt(double(in_));
    auto w = ps->Param(w_);
    // Row-major draw order (PyTorch's memory order), so a seed means the same thing everywhere.
    for (int o = 0; o < out_; ++o)
      for (int i = 0; i < in_; ++i) w(o, i) = T(rng.Uniform(-bound, bound));
    if (has_bias_) {
      auto b = ps->Param(b_);
      for (int o = 0; o < out_; ++o) b(o, 0) = T(rng.Uniform(-bound, bound));
    }
  }

  // Orthogonal initialisation (Saxe et al.; flax's and many JAX/TF agents' default), biases
  // zero: rows [row0, row0 + rows) of W become gain * (orthonormal rows if rows <= in, else
  // orthonormal columns), from the QR factorisation of a standard normal matrix with R's
  // diagonal made positive. Several row blocks (fused heads) are initialised independently.
  void InitOrthogonal(ParamStore<T>* ps, Rng& rng, double gain, int row0 = 0, int rows = -1) const {
    if (rows < 0) rows = out_ - row0;
    AFB_CHECK(row0 >= 0 && rows > 0 && row0 + rows <= out_, "InitOrthogonal: rows out of range");
    const int big = std::max(rows, in_), small = std::min(rows, in_);
    Eigen::MatrixXd a(big, small);
    for (int j = 0; j < small; ++j)
      for (int i = 0; i < big; ++i) a(i, j) = rng.Normal();
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
    Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(big, small);
    const Eigen::MatrixXd r = qr.matrixQR().topRows(small).template triangularView<Eigen::Upper>();
    for (int j = 0; j < small; ++j)
      if (r(j, j) < 0) q.col(j) *= -1.0;
    auto w = ps->Param(w_);
    for (int o = 0; o < rows; ++o)
      for (int i = 0; i < in_; ++i) w(row0 + o, i) = T(gain * (rows >= in_ ? q(o, i) : q(i, o)));
    if (has_bias_) ps->Param(b_).middleRows(row0, rows).setZero();
  }

  // x (in x N) -> y (out x N)
  void Forward(const ParamStore<T>& ps, CMatRef<T> x, MatRef<T> y) const {
    Gemm<T>(ps.Param(w_), false, x, false, y, false);
    if (has_bias_) y.colwise() += ps.Param(b_).col(0);
  }

  // dW += dy x^T;  db += sum_n dy;  dx += W^T dy
  // overwrite_grads: dW, db = ... instead of += (saves zeroing when this is the only backward);
  // overwrite_dx: dx = W^T dy (saves zeroing a workspace that nothing else adds into).
  void Backward(const ParamStore<T>& ps, CMatRef<T> x, CMatRef<T> dy, MatRef<T> dx,
                ParamStore<T>* grads, bool overwrite_grads = false,
                bool overwrite_dx = false) const {
    if (grads) {
      auto dw = grads->Grad(w_);
      Gemm<T>(dy, false, x, true, dw, !overwrite_grads);
      if (has_bias_) {
        auto db = grads->Grad(b_).col(0);
        if (overwrite_grads) db.setZero();
        for (Eigen::Index n = 0; n < dy.cols(); ++n) db += dy.col(n);  // column adds vectorise
      }
    }
    if (dx.size()) Gemm<T>(ps.Param(w_), true, dy, false, dx, !overwrite_dx);
  }

  int in() const { return in_; }
  int out() const { return out_; }
  const ParamSlice& weight() const { return w_; }
  const ParamSlice& bias() const { return b_; }
  // Multiply-adds of one forward for N samples (for GFLOP/s counters: 2 * MacsPerSample * N).
  int64_t MacsPerSample() const { return int64_t{in_} * out_; }

 private:
  int in_ = 0, out_ = 0;
  bool has_bias_ = true;
  ParamSlice w_, b_;
};

// ---------------------------------------------------------------------------------------------
// Element-wise activations. Forward may run in place (y aliasing x).

// y = max(x, 0)
template <typename T>
void ReluForward(CMatRef<T> x, MatRef<T> y) {
  y = x.cwiseMax(T(0));
}
// dx += dy * [y > 0]   (needs only the output)
template <typename T>
void ReluBackward(CMatRef<T> y, CMatRef<T> dy, MatRef<T> dx) {
  dx.array() += (y.array() > T(0)).select(dy.array(), T(0));
}

// y = tanh(x)
template <typename T>
void TanhForward(CMatRef<T> x, MatRef<T> y) {
  y = x.array().tanh().matrix();
}
// dx += dy * (1 - y^2)
template <typename T>
void TanhBackward(CMatRef<T> y, CMatRef<T> dy, MatRef<T> dx) {
  dx.array() += dy.array() * (T(1) - y.array().square());
}

// PyTorch's exact GELU: y = x/2 * (1 + erf(x / sqrt 2))
template <typename T>
void GeluForward(CMatRef<T> x, MatRef<T> y) {
  for (Eigen::Index c = 0; c < x.cols(); ++c)
    for (Eigen::Index r = 0; r < x.rows(); ++r) {
      const T v = x(r, c);
      y(r, c) = T(0.5) * v * (T(1) + std::erf(v * T(M_SQRT1_2)));
    }
}
// dx += dy * (Phi(x) + x phi(x)),  Phi = normal cdf, phi = normal pdf   (needs the input)
template <typename T>
void GeluBackward(CMatRef<T> x, CMatRef<T> dy, MatRef<T> dx) {
  const T inv_sqrt_2pi = T(0.3989422804014327);
  for (Eigen::Index c = 0; c < x.cols(); ++c)
    for (Eigen::Index r = 0; r < x.rows(); ++r) {
      const T v = x(r, c);
      const T cdf = T(0.5) * (T(1) + std::erf(v * T(M_SQRT1_2)));
      const T pdf = inv_sqrt_2pi * std::exp(T(-0.5) * v * v);
      dx(r, c) += dy(r, c) * (cdf + v * pdf);
    }
}

// ---------------------------------------------------------------------------------------------
// Dropout masks: mask[0..n) = 0 with probability p, else `keep`. Each 64 random bits make two
// decisions (a 32-bit draw below round-down(p * 2^32) drops, so p is met to within 2^-32): the low
// half decides entry 2i, the high half entry 2i + 1. The draws go through a small buffer so that
// the comparisons vectorise; the generator's own chain is then the only serial part.
template <typename T>
void DropoutMask(Rng& rng, double p, T keep, T* mask, int64_t n) {
  const auto threshold = static_cast<uint32_t>(static_cast<uint64_t>(std::ldexp(p, 32)));
  constexpr int64_t kPairs = 256;  // draws per buffer
  alignas(64) uint32_t bits[2 * kPairs];
  int64_t i = 0;
  while (i + 1 < n) {
    const int64_t pairs = std::min(kPairs, (n - i) / 2);
    for (int64_t k = 0; k < pairs; ++k) {
      const uint64_t r = rng.Next();
      bits[2 * k] = static_cast<uint32_t>(r);
      bits[2 * k + 1] = static_cast<uint32_t>(r >> 32);
    }
    T* out = mask + i;
    for (int64_t k = 0; k < 2 * pairs; ++k) out[k] = bits[k] < threshold ? T(0) : keep;
    i += 2 * pairs;
  }
  if (i < n) mask[i] = static_cast<uint32_t>(rng.Next()) < threshold ? T(0) : keep;
}

// Dropout masks as DropoutMask makes them (0 with probability p, else `keep`, to within 2^-32),
// drawn from kMaskLanes independent xoshiro256** streams at once, seeded by 4 * kMaskLanes
// draws of rng (its only use of rng): each step advances every stream once and decides
// 2 * kMaskLanes entries, the low 32 bits of stream l deciding entry l and the high 32 bits
// entry kMaskLanes + l. As deterministic as DropoutMask but other decisions; with no serial
// chain the streams vectorise, at about 4x DropoutMask's rate (nn_bench BM_DropoutMask).
inline constexpr int kMaskLanes = 8;
template <typename T>
void DropoutMaskLanes(Rng& rng, double p, T keep, T* mask, int64_t n) {
  // kMaskLanes streams as one vector (GCC and Clang vector extensions: one AVX-512 register
  // here, split or emulated elsewhere with the same results)
  using U64 = uint64_t __attribute__((vector_size(8 * kMaskLanes)));
  constexpr int L = kMaskLanes;
  const auto threshold = static_cast<uint32_t>(static_cast<uint64_t>(std::ldexp(p, 32)));
  U64 s0, s1, s2, s3;
  for (int l = 0; l < L; ++l) {
    s0[l] = rng.Next();
    s1[l] = rng.Next();
    s2[l] = rng.Next();
    s3[l] = rng.Next();
  }
  alignas(64) uint64_t r[L];
  for (int64_t i = 0; i < n; i += 2 * L) {
    const U64 a = s1 * 5;
    const U64 b = ((a << 7) | (a >> 57)) * 9;
    const U64 t = s1 << 17;
    s2 ^= s0;
    s3 ^= s1;
    s1 ^= s2;
    s0 ^= s3;
    s2 ^= t;
    s3 = (s3 << 45) | (s3 >> 19);
    T* out = mask + i;
    if (n - i >= 2 * L) {
      if constexpr (std::is_same_v<T, float>) {  // compares and selects as vectors too
        using U32 = uint32_t __attribute__((vector_size(4 * L)));
        using F32 = float __attribute__((vector_size(4 * L)));
        const U32 lo = __builtin_convertvector(b, U32), hi = __builtin_convertvector(b >> 32, U32);
        const F32 zero = {}, kept = zero + keep;
        const F32 out_lo = lo < threshold ? zero : kept, out_hi = hi < threshold ? zero : kept;
        std::memcpy(out, &out_lo, sizeof out_lo);
        std::memcpy(out + L, &out_hi, sizeof out_hi);
        continue;
      }
    }
    std::memcpy(r, &b, sizeof r);
    for (int64_t k = 0; k < std::min<int64_t>(2 * L, n - i); ++k) {
      const uint64_t x = k < L ? r[k] : r[k - L] >> 32;
      out[k] = static_cast<uint32_t>(x) < threshold ? T(0) : keep;
    }
  }
}

// How a Dropout draws its masks: DropoutMask (one stream) or DropoutMaskLanes.
enum class MaskDraw { kSerial, kLanes };
template <typename T>
void DrawDropoutMask(MaskDraw draw, Rng& rng, double p, T keep, T* mask, int64_t n) {
  if (draw == MaskDraw::kLanes)
    DropoutMaskLanes<T>(rng, p, keep, mask, n);
  else
    DropoutMask<T>(rng, p, keep, mask, n);
}

// Dropout (inverted): y = x * mask, mask = 1/(1-p) with probability 1-p, else 0. Identity in
// eval mode or with p = 0 (mask is left empty then). The mask is the cache.
template <typename T>
class Dropout {
 public:
  explicit Dropout(double p = 0.0, MaskDraw draw = MaskDraw::kSerial) : p_(p), draw_(draw) {
    AFB_CHECK(p >= 0.0 && p < 1.0, "dropout probability {} is not in [0, 1)", p);
  }
  bool Active(bool training) const { return training && p_ > 0.0; }

  // x (C x N) -> y (C x N); the mask takes C*N decisions from rng in column-major order
  // (DropoutMask, or DropoutMaskLanes) when active.
  void Forward(bool training, Rng& rng, CMatRef<T> x, Mat<T>* mask, MatRef<T> y) const {
    if (!Active(training)) {
      if (y.data() != x.data()) y = x;
      return;
    }
    AFB_CHECK(mask->rows() == x.rows() && mask->cols() == x.cols(), "dropout mask {}x{} vs {}x{}",
              mask->rows(), mask->cols(), x.rows(), x.cols());
    DrawDropoutMask<T>(draw_, rng, p_, T(1.0 / (1.0 - p_)), mask->data(), mask->size());
    y = x.cwiseProduct(*mask);
  }
  // dx += dy * mask
  void Backward(bool training, const Mat<T>& mask, CMatRef<T> dy, MatRef<T> dx) const {
    if (!Active(training))
      dx += dy;
    else
      dx += dy.cwiseProduct(mask);
  }
  // dx = dy * mask (overwrites: for a workspace nothing else adds into)
  void BackwardInto(bool training, const Mat<T>& mask, CMatRef<T> dy, MatRef<T> dx) const {
    if (!Active(training))
      dx = dy;
    else
      dx = dy.cwiseProduct(mask);
  }
  double p() const { return p_; }

 private:
  double p_ = 0.0;
  MaskDraw draw_ = MaskDraw::kSerial;
};

// ---------------------------------------------------------------------------------------------
// LayerNorm over channels (rows), per column: y = (x - mean) * rstd * gamma + beta,
// rstd = 1/sqrt(var + eps), var biased. gamma = 1, beta = 0 at init (PyTorch).
template <typename T>
struct LayerNormCache {
  Mat<T> xhat;   // (C x N) normalised input
  Mat<T> rstd;   // (1 x N)
  Mat<T> dxhat;  // (C x N) backward workspace
  void Allocate(int C, int N) {
    xhat.resize(C, N);
    rstd.resize(1, N);
    dxhat.resize(C, N);
  }
};

template <typename T>
class LayerNorm {
 public:
  LayerNorm() = default;
  LayerNorm(ParamStore<T>* ps, const std::string& name, int C, double eps = 1e-5)
      : C_(C), eps_(eps) {
    g_ = ps->Add(name + ".weight", C, 1);
    b_ = ps->Add(name + ".bias", C, 1);
  }
  void Init(ParamStore<T>* ps) const {
    ps->Param(g_).setOnes();
    ps->Param(b_).setZero();
  }

  // x (C x N) -> y (C x N)
  void Forward(const ParamStore<T>& ps, CMatRef<T> x, LayerNormCache<T>* cache, MatRef<T> y) const {
    const auto g = ps.Param(g_).col(0);
    const auto b = ps.Param(b_).col(0);
    for (Eigen::Index n = 0; n < x.cols(); ++n) {
      const T mean = x.col(n).mean();
      const T var = (x.col(n).array() - mean).square().mean();
      const T rstd = T(1) / std::sqrt(var + T(eps_));
      cache->rstd(0, n) = rstd;
      cache->xhat.col(n) = (x.col(n).array() - mean) * rstd;
      y.col(n) = cache->xhat.col(n).cwiseProduct(g) + b;
    }
  }

  // dgamma += sum_n dy*xhat;  dbeta += sum_n dy;
  // dx += rstd * (dxhat - mean_c(dxhat) - xhat * mean_c(dxhat*xhat)),  dxhat = dy*gamma
  // overwrite_dx: dx = ... instead of += (saves zeroing a workspace nothing else adds into).
  void Backward(const ParamStore<T>& ps, LayerNormCache<T>* cache, CMatRef<T> dy, MatRef<T> dx,
                ParamStore<T>* grads, bool overwrite_dx = false) const {
    const auto g = ps.Param(g_).col(0);
    if (grads) {
      grads->Grad(g_).col(0) += dy.cwiseProduct(cache->xhat).rowwise().sum();
      grads->Grad(b_).col(0) += dy.rowwise().sum();
    }
    if (!dx.size()) return;
    cache->dxhat = dy.array().colwise() * g.array();
    for (Eigen::Index n = 0; n < dy.cols(); ++n) {
      const T m1 = cache->dxhat.col(n).mean();
      const T m2 = cache->dxhat.col(n).dot(cache->xhat.col(n)) / T(C_);
      const auto d =
          cache->rstd(0, n) * (cache->dxhat.col(n).array() - m1 - cache->xhat.col(n).array() * m2);
      if (overwrite_dx)
        dx.col(n).array() = d;
      else
        dx.col(n).array() += d;
    }
  }

  int channels() const { return C_; }

 private:
  int C_ = 0;
  double eps_ = 1e-5;
  ParamSlice g_, b_;
};

// ---------------------------------------------------------------------------------------------
// Embedding: y[:, n] = table[:, idx[n]], table (C x V) (the transpose of PyTorch's (V x C)
// weight, so an entry is one contiguous column). Init N(0, 1) (PyTorch).
template <typename T>
class Embedding {
 public:
  Embedding() = default;
  Embedding(ParamStore<T>* ps, const std::string& name, int V, int C) : V_(V), C_(C) {
    w_ = ps->Add(name + ".weight", C, V);
  }
  void Init(ParamStore<T>* ps, Rng& rng) const {
    auto w = ps->Param(w_);
    for (int v = 0; v < V_; ++v)
      for (int c = 0; c < C_; ++c) w(c, v) = T(rng.Normal());
  }

  // idx (N indices in [0, V)) -> y (C x N)
  void Forward(const ParamStore<T>& ps, const int32_t* idx, MatRef<T> y) const {
    const auto w = ps.Param(w_);
    for (Eigen::Index n = 0; n < y.cols(); ++n) {
      AFB_CHECK(idx[n] >= 0 && idx[n] < V_, "embedding index {} at {} not in [0, {})", idx[n], n,
                V_);
      y.col(n) = w.col(idx[n]);
    }
  }
  // dtable[:, idx[n]] += dy[:, n]
  void Backward(const int32_t* idx, CMatRef<T> dy, ParamStore<T>* grads) const {
    if (!grads) return;
    auto gw = grads->Grad(w_);
    for (Eigen::Index n = 0; n < dy.cols(); ++n) gw.col(idx[n]) += dy.col(n);
  }
  const ParamSlice& weight() const { return w_; }

 private:
  int V_ = 0, C_ = 0;
  ParamSlice w_;
};

}  // namespace afb::nn
