// Mlp: Linear layers with an activation after every hidden layer and none after the last.
//
// sizes = {in, h1, ..., out}. SAC's actor is Mlp({obs, 256, 256, 2*act}, kRelu) (mean and
// log_std heads fused into one Linear: rows [0, act) are the mean head, [act, 2 act) log_std);
// each critic is Mlp({obs + act, 256, 256, 1}, kRelu).
#pragma once

#include <string>
#include <vector>

#include "algos/nn/layers.h"

namespace afb::nn {

enum class Activation { kRelu, kTanh, kGelu };

template <typename T>
struct MlpCache {
  std::vector<Mat<T>> z;   // z[l] (sizes[l+1] x N): pre-activation (kept for GELU only)
  std::vector<Mat<T>> h;   // h[l] (sizes[l+1] x N): hidden outputs after activation
  std::vector<Mat<T>> dh;  // dh[l]: backward workspace, same shapes as h
  int n = 0;
};

template <typename T>
class Mlp {
 public:
  Mlp() = default;
  Mlp(ParamStore<T>* ps, const std::string& name, std::vector<int> sizes, Activation act)
      : sizes_(std::move(sizes)), act_(act) {
    AFB_CHECK_GE(sizes_.size(), size_t{2}, "an Mlp needs input and output sizes");
    for (size_t l = 0; l + 1 < sizes_.size(); ++l)
      layers_.emplace_back(ps, name + "." + std::to_string(l), sizes_[l], sizes_[l + 1]);
  }

  void Init(ParamStore<T>* ps, Rng& rng) const {
    for (const auto& layer : layers_) layer.Init(ps, rng);
  }

  // Orthogonal weights and zero biases: gain `hidden_gain` for the hidden layers; the output
  // layer's rows split into blocks (out_blocks[k] rows with gain out_gains[k]), each its own
  // orthogonal matrix (fused heads). Empty blocks: one block of all rows with gain 1.
  void InitOrthogonal(ParamStore<T>* ps, Rng& rng, double hidden_gain,
                      const std::vector<int>& out_blocks = {},
                      const std::vector<double>& out_gains = {}) const {
    for (size_t l = 0; l + 1 < layers_.size(); ++l) layers_[l].InitOrthogonal(ps, rng, hidden_gain);
    if (out_blocks.empty()) {
      layers_.back().InitOrthogonal(ps, rng, 1.0);
      return;
    }
    AFB_CHECK_EQ(out_blocks.size(), out_gains.size(), "InitOrthogonal: blocks vs gains");
    int row = 0;
    for (size_t k = 0; k < out_blocks.size(); ++k) {
      layers_.back().InitOrthogonal(ps, rng, out_gains[k], row, out_blocks[k]);
      row += out_blocks[k];
    }
    AFB_CHECK_EQ(row, sizes_.back(), "InitOrthogonal: blocks must cover the output rows");
  }

  // Sizes every buffer for N samples (the only allocation).
  void AllocateCache(MlpCache<T>* c, int N) const {
    const size_t L = layers_.size();
    c->z.resize(L);
    c->h.resize(L);
    c->dh.resize(L);
    for (size_t l = 0; l < L; ++l) {
      if (act_ == Activation::kGelu && l + 1 < L) c->z[l].resize(sizes_[l + 1], N);
      c->h[l].resize(sizes_[l + 1], N);
      c->dh[l].resize(sizes_[l + 1], N);
    }
    c->n = N;
  }

  // x (in x N) -> y (out x N)
  void Forward(const ParamStore<T>& ps, CMatRef<T> x, MlpCache<T>* c, MatRef<T> y) const {
    AFB_CHECK_EQ(c->n, int(x.cols()), "Mlp cache allocated for another batch size");
    const size_t L = layers_.size();
    for (size_t l = 0; l + 1 < L; ++l) {
      // h[l] = act(W_l h[l-1] + b_l)
      const CMatRef<T> in = l == 0 ? x : CMatRef<T>(c->h[l - 1]);
      if (act_ == Activation::kGelu) {
        layers_[l].Forward(ps, in, c->z[l]);
        GeluForward<T>(c->z[l], c->h[l]);
      } else {
        // h = act(W x + b) with the bias and the activation in one pass
        Mat<T>& h = c->h[l];
        Gemm<T>(ps.Param(layers_[l].weight()), false, in, false, h, false);
        const auto b = ps.Param(layers_[l].bias()).col(0);
        for (Eigen::Index n = 0; n < h.cols(); ++n) {
          if (act_ == Activation::kRelu)
            h.col(n) = (h.col(n) + b).cwiseMax(T(0));
          else
            h.col(n) = (h.col(n) + b).array().tanh().matrix();
        }
      }
    }
    // y = W_L h[L-2] + b_L
    layers_[L - 1].Forward(ps, L == 1 ? x : CMatRef<T>(c->h[L - 2]), y);
  }

  // dy (out x N) -> dx (in x N) += ...; grads += ... (grads may be nullptr: input grad only;
  // overwrite_grads: grads = ... instead, so the caller need not zero them first)
  void Backward(const ParamStore<T>& ps, CMatRef<T> x, MlpCache<T>* c, CMatRef<T> dy, MatRef<T> dx,
                ParamStore<T>* grads, bool overwrite_grads = false) const {
    const size_t L = layers_.size();
    for (size_t l = L; l-- > 0;) {
      // dz: dy for the last layer, else dh[l] * act'(.)
      const CMatRef<T> in = l == 0 ? x : CMatRef<T>(c->h[l - 1]);
      const bool last = l + 1 == L;
      Mat<T>& d = c->dh[l];
      if (!last) {
        // activation backward in place: d <- d * act'(.)
        if (act_ == Activation::kRelu)
          d = (c->h[l].array() > T(0)).select(d.array(), T(0));
        else if (act_ == Activation::kTanh)
          d.array() *= T(1) - c->h[l].array().square();
        else
          GeluGradInPlace(c->z[l], &d);
      }
      const CMatRef<T> dz = last ? dy : CMatRef<T>(d);
      if (l == 0) {
        layers_[l].Backward(ps, in, dz, dx, grads, overwrite_grads);  // adds into dx
      } else {
        // parameter gradients, then the hidden gradient assigned (a workspace, not +=)
        layers_[l].Backward(ps, in, dz, NoInputGrad<T>(), grads, overwrite_grads);
        Gemm<T>(ps.Param(layers_[l].weight()), true, dz, false, c->dh[l - 1], false);
      }
    }
  }

  // Backward split into `parts` fixed tasks per layer, run by `run(parts, task)` (a TaskTeam):
  // task k writes rows [k R/parts, (k+1) R/parts) of each dW, db and columns
  // [k N/parts, (k+1) N/parts) of each hidden gradient. The split depends on `parts` only,
  // never on the thread count, so results are identical however the tasks are scheduled.
  // Parameter gradients are overwritten (not added); no input gradient.
  template <typename Runner>
  void BackwardSplit(const ParamStore<T>& ps, CMatRef<T> x, MlpCache<T>* c, CMatRef<T> dy,
                     ParamStore<T>* grads, int parts, Runner&& run) const {
    const size_t L = layers_.size();
    for (size_t l = L; l-- > 0;) {
      const bool last = l + 1 == L;
      const CMatRef<T> in = l == 0 ? x : CMatRef<T>(c->h[l - 1]);
      const CMatRef<T> dz = last ? dy : CMatRef<T>(c->dh[l]);
      const Linear<T>& lin = layers_[l];
      const Eigen::Index R = lin.out(), N = dz.cols();
      run(parts, [&](int k) {
        // dW, db rows of this part
        const Eigen::Index r0 = R * k / parts, r1 = R * (k + 1) / parts;
        if (r1 > r0) {
          Gemm<T>(dz.middleRows(r0, r1 - r0), false, in, true,
                  grads->Grad(lin.weight()).middleRows(r0, r1 - r0), false);
          auto db = grads->Grad(lin.bias()).col(0).segment(r0, r1 - r0);
          db.setZero();
          for (Eigen::Index n = 0; n < N; ++n) db += dz.col(n).segment(r0, r1 - r0);
        }
        if (l == 0) return;
        // hidden gradient columns of this part, then the activation backward on them
        const Eigen::Index c0 = N * k / parts, c1 = N * (k + 1) / parts;
        if (c1 <= c0) return;
        auto d = c->dh[l - 1].middleCols(c0, c1 - c0);
        Gemm<T>(ps.Param(lin.weight()), true, dz.middleCols(c0, c1 - c0), false, d, false);
        const auto h = c->h[l - 1].middleCols(c0, c1 - c0);
        if (act_ == Activation::kRelu)
          d = (h.array() > T(0)).select(d.array(), T(0));
        else if (act_ == Activation::kTanh)
          d.array() *= T(1) - h.array().square();
        else
          for (Eigen::Index j = 0; j < d.cols(); ++j)
            for (Eigen::Index i = 0; i < d.rows(); ++i) {
              const T v = c->z[l - 1](i, c0 + j);
              const T cdf = T(0.5) * (T(1) + std::erf(v * T(M_SQRT1_2)));
              d(i, j) *= cdf + v * T(0.3989422804014327) * std::exp(T(-0.5) * v * v);
            }
      });
    }
  }

  const std::vector<int>& sizes() const { return sizes_; }
  const std::vector<Linear<T>>& layers() const { return layers_; }
  int64_t MacsPerSample() const {
    int64_t m = 0;
    for (const auto& l : layers_) m += l.MacsPerSample();
    return m;
  }

 private:
  static void GeluGradInPlace(const Mat<T>& z, Mat<T>* d) {
    const T inv_sqrt_2pi = T(0.3989422804014327);
    for (Eigen::Index i = 0; i < z.size(); ++i) {
      const T v = z.data()[i];
      const T cdf = T(0.5) * (T(1) + std::erf(v * T(M_SQRT1_2)));
      d->data()[i] *= cdf + v * inv_sqrt_2pi * std::exp(T(-0.5) * v * v);
    }
  }

  std::vector<int> sizes_;
  Activation act_ = Activation::kRelu;
  std::vector<Linear<T>> layers_;
};

}  // namespace afb::nn
