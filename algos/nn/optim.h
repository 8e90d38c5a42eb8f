// Optimisers over a flat parameter buffer: Adam / AdamW, linear warmup, global-norm clipping,
// Polyak averaging. The moments m, v have the ParamStore's layout (index i <-> parameter i).
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "algos/nn/param_store.h"
#include "core/binary_io.h"

namespace afb::nn {

struct AdamConfig {
  double lr = 3e-4;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 0.0;
  // false: Adam's L2 penalty (g += wd * p); true: AdamW's decoupled decay (p *= 1 - lr * wd).
  bool decoupled_weight_decay = false;
};

// PyTorch's AdamW defaults (weight decay 0.01, decoupled).
inline AdamConfig AdamWConfig(double lr, double weight_decay = 0.01) {
  AdamConfig c;
  c.lr = lr;
  c.weight_decay = weight_decay;
  c.decoupled_weight_decay = true;
  return c;
}

template <typename T>
class Adam {
 public:
  Adam() = default;
  Adam(const AdamConfig& config, int64_t size) : config_(config), m_(size, T(0)), v_(size, T(0)) {}

  // One step with learning rate lr (config().lr unless a schedule says otherwise):
  //   m = b1 m + (1 - b1) g;  v = b2 v + (1 - b2) g^2
  //   p -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)      (PyTorch's arithmetic)
  void Step(T* params, const T* grads, double lr) {
    ++step_;
    const double bc1 = 1.0 - std::pow(config_.beta1, double(step_));
    const double bc2 = 1.0 - std::pow(config_.beta2, double(step_));
    const T step_size = T(lr / bc1);
    const T sqrt_bc2 = T(std::sqrt(bc2));
    const T b1 = T(config_.beta1), b2 = T(config_.beta2), eps = T(config_.eps);
    const T wd = T(config_.weight_decay), decay = T(1.0 - lr * config_.weight_decay);
    const bool l2 = config_.weight_decay != 0.0 && !config_.decoupled_weight_decay;
    const bool decoupled = config_.weight_decay != 0.0 && config_.decoupled_weight_decay;
    using Arr = Eigen::Array<T, Eigen::Dynamic, 1>;
    Eigen::Map<Arr> p(params, size()), m(m_.data(), size()), v(v_.data(), size());
    Eigen::Map<const Arr> g0(grads, size());
    // Vectorised over the whole buffer; sqrt and division are exactly rounded, so this is the
    // same arithmetic as a scalar loop.
    if (l2) {
      for (int64_t i = 0; i < size(); ++i) {
        const T g = grads[i] + wd * params[i];
        m[i] = b1 * m[i] + (T(1) - b1) * g;
        v[i] = b2 * v[i] + (T(1) - b2) * g * g;
      }
    } else {
      m = b1 * m + (T(1) - b1) * g0;
      v = b2 * v + (T(1) - b2) * g0.square();
    }
    if (decoupled) p *= decay;
    p -= step_size * m / (v.sqrt() / sqrt_bc2 + eps);
  }
  void Step(ParamStore<T>* ps, double lr) {
    AFB_CHECK_EQ(ps->size(), size(), "Adam sized for another parameter store");
    Step(ps->params(), ps->grads(), lr);
  }
  void Step(ParamStore<T>* ps) { Step(ps, config_.lr); }

  int64_t size() const { return int64_t(m_.size()); }
  int64_t step() const { return step_; }
  const AdamConfig& config() const { return config_; }
  const std::vector<T>& m() const { return m_; }
  const std::vector<T>& v() const { return v_; }

  // State for bitwise resume: step count and both moments.
  void Save(BinaryWriter* w) const {
    w->Put<int64_t>(step_);
    w->PutVector(m_);
    w->PutVector(v_);
  }
  void Load(BinaryReader* r) {
    step_ = r->Get<int64_t>();
    AFB_CHECK_GE(step_, int64_t{0}, "{}: negative Adam step count", r->what());
    r->GetArrayExact(m_.data(), m_.size());
    r->GetArrayExact(v_.data(), v_.size());
  }

 private:
  AdamConfig config_;
  std::vector<T> m_, v_;
  int64_t step_ = 0;
};

// Linear warmup: base_lr * min((step + 1) / warmup_steps, 1)  (AFDT's LambdaLR; step from 0).
inline double WarmupLr(double base_lr, int64_t step, int64_t warmup_steps) {
  if (warmup_steps <= 0) return base_lr;
  return base_lr * std::min(double(step + 1) / double(warmup_steps), 1.0);
}

// Scales grads so their global L2 norm is at most max_norm (PyTorch clip_grad_norm_:
// coef = max_norm / (norm + 1e-6), applied when below 1). Returns the norm before clipping.
template <typename T>
double ClipGradNorm(T* grads, int64_t n, double max_norm) {
  double sq = 0;
  for (int64_t i = 0; i < n; ++i) sq += double(grads[i]) * double(grads[i]);
  const double norm = std::sqrt(sq);
  const double coef = max_norm / (norm + 1e-6);
  if (coef < 1.0)
    for (int64_t i = 0; i < n; ++i) grads[i] = T(grads[i] * coef);
  return norm;
}

// Polyak averaging: target = (1 - tau) target + tau source (SB3's mul_ then add order).
template <typename T>
void PolyakUpdate(const ParamStore<T>& source, double tau, ParamStore<T>* target) {
  AFB_CHECK(source.SameLayout(*target), "PolyakUpdate: parameter layouts differ");
  const T keep = T(1.0 - tau), mix = T(tau);
  using Arr = Eigen::Array<T, Eigen::Dynamic, 1>;
  Eigen::Map<const Arr> s(source.params(), source.size());
  Eigen::Map<Arr> t(target->params(), target->size());
  t = t * keep + mix * s;
}

}  // namespace afb::nn
