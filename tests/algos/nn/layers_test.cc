// Finite-difference checks of every layer's input and parameter gradients, in double.
#include "algos/nn/layers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "algos/nn/attention.h"
#include "algos/nn/losses.h"
#include "algos/nn/mlp.h"
#include "tests/algos/nn/grad_check.h"

namespace afb::nn {
namespace {

using testing::ExpectGradMatches;
using testing::MatD;
using testing::Project;
using testing::RandomMat;

TEST(LinearTest, Gradients) {
  Rng rng(1);
  ParamStore<double> ps;
  Linear<double> lin(&ps, "fc", 5, 4);
  ps.Allocate();
  lin.Init(&ps, rng);
  MatD x = RandomMat(5, 3, rng), r = RandomMat(4, 3, rng), y(4, 3), dx = MatD::Zero(5, 3);
  auto loss = [&] {
    lin.Forward(ps, x, y);
    return Project(r, y);
  };
  loss();
  lin.Backward(ps, x, r, dx, &ps);
  ExpectGradMatches("linear params", ps.params(), ps.size(), ps.grads(), loss, &ps);
  ExpectGradMatches("linear input", x.data(), x.size(), dx.data(), loss);
}

TEST(LinearTest, DefaultInitBound) {
  Rng rng(2);
  ParamStore<float> ps;
  Linear<float> lin(&ps, "fc", 64, 32);
  ps.Allocate();
  lin.Init(&ps, rng);
  const float bound = 1.0f / 8.0f;
  for (int64_t i = 0; i < ps.size(); ++i) ASSERT_LE(std::abs(ps.params()[i]), bound) << i;
  EXPECT_GT(ps.Param(lin.weight()).cwiseAbs().maxCoeff(), 0.9f * bound);
}

// Orthogonal init: W W^T = gain^2 I when out <= in (orthonormal rows), W^T W = gain^2 I when
// out > in (orthonormal columns); biases zero; fused row blocks are orthogonal each on their own.
TEST(LinearTest, OrthogonalInit) {
  Rng rng(4);
  ParamStore<double> ps;
  Linear<double> wide(&ps, "wide", 64, 16), tall(&ps, "tall", 16, 64), fused(&ps, "fused", 32, 8);
  ps.Allocate();
  ps.Param(wide.bias()).setOnes();
  wide.InitOrthogonal(&ps, rng, 2.0);
  tall.InitOrthogonal(&ps, rng, std::sqrt(2.0));
  fused.InitOrthogonal(&ps, rng, 5.0 / 3.0, 0, 4);
  fused.InitOrthogonal(&ps, rng, 1.0, 4, 4);
  const Mat<double> w = ps.Param(wide.weight()), t = ps.Param(tall.weight());
  EXPECT_LT((w * w.transpose() - 4.0 * Mat<double>::Identity(16, 16)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((t.transpose() * t - 2.0 * Mat<double>::Identity(16, 16)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(ps.Param(wide.bias()).cwiseAbs().maxCoeff(), 0.0);
  const Mat<double> f = ps.Param(fused.weight());
  const Mat<double> mean = f.topRows(4), log_std = f.bottomRows(4);
  EXPECT_LT(
      (mean * mean.transpose() - 25.0 / 9.0 * Mat<double>::Identity(4, 4)).cwiseAbs().maxCoeff(),
      1e-12);
  EXPECT_LT((log_std * log_std.transpose() - Mat<double>::Identity(4, 4)).cwiseAbs().maxCoeff(),
            1e-12);
  // Not a fixed matrix: another stream gives another one.
  Rng other(5);
  wide.InitOrthogonal(&ps, other, 2.0);
  EXPECT_GT((ps.Param(wide.weight()) - w).cwiseAbs().maxCoeff(), 0.1);
}

// Two backwards add: the gradient doubles.
TEST(LinearTest, BackwardAccumulates) {
  Rng rng(3);
  ParamStore<double> ps;
  Linear<double> lin(&ps, "fc", 3, 2);
  ps.Allocate();
  lin.Init(&ps, rng);
  MatD x = RandomMat(3, 4, rng), r = RandomMat(2, 4, rng), y(2, 4);
  MatD dx1 = MatD::Zero(3, 4);
  lin.Forward(ps, x, y);
  lin.Backward(ps, x, r, dx1, &ps);
  const std::vector<double> once(ps.grads(), ps.grads() + ps.size());
  MatD dx2 = dx1;
  lin.Backward(ps, x, r, dx2, &ps);
  for (int64_t i = 0; i < ps.size(); ++i) EXPECT_DOUBLE_EQ(ps.grads()[i], 2 * once[i]) << i;
  EXPECT_TRUE(dx2.isApprox(2 * dx1));
}

template <typename F, typename B>
void CheckActivation(const char* name, F forward, B backward, bool needs_output) {
  Rng rng(4);
  MatD x = RandomMat(6, 5, rng), r = RandomMat(6, 5, rng), y(6, 5), dx = MatD::Zero(6, 5);
  auto loss = [&] {
    forward(x, y);
    return Project(r, y);
  };
  loss();
  backward(needs_output ? y : x, r, dx);
  ExpectGradMatches(name, x.data(), x.size(), dx.data(), loss);
}

TEST(ActivationTest, Gradients) {
  CheckActivation(
      "relu", [](const MatD& x, MatD& y) { ReluForward<double>(x, y); },
      [](const MatD& y, const MatD& dy, MatD& dx) { ReluBackward<double>(y, dy, dx); }, true);
  CheckActivation(
      "tanh", [](const MatD& x, MatD& y) { TanhForward<double>(x, y); },
      [](const MatD& y, const MatD& dy, MatD& dx) { TanhBackward<double>(y, dy, dx); }, true);
  CheckActivation(
      "gelu", [](const MatD& x, MatD& y) { GeluForward<double>(x, y); },
      [](const MatD& x, const MatD& dy, MatD& dx) { GeluBackward<double>(x, dy, dx); }, false);
}

TEST(GeluTest, MatchesErfDefinition) {
  MatD x(1, 3);
  x << -1.0, 0.5, 2.0;
  MatD y(1, 3);
  GeluForward<double>(x, y);
  // x * Phi(x) with Phi from erfc
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(y(0, i), x(0, i) * 0.5 * std::erfc(-x(0, i) / std::sqrt(2.0)), 1e-15);
}

TEST(DropoutTest, GradientsWithFixedMaskAndEvalIdentity) {
  Dropout<double> drop(0.3);
  Rng rng(5);
  MatD x = RandomMat(4, 50, rng), r = RandomMat(4, 50, rng), y(4, 50), mask(4, 50);
  MatD dx = MatD::Zero(4, 50);
  auto loss = [&] {
    Rng fixed(77);  // same mask every call
    drop.Forward(true, fixed, x, &mask, y);
    return Project(r, y);
  };
  loss();
  drop.Backward(true, mask, r, dx);
  ExpectGradMatches("dropout input", x.data(), x.size(), dx.data(), loss);
  const double zeros = (mask.array() == 0).cast<double>().mean();
  EXPECT_NEAR(zeros, 0.3, 0.1);
  MatD y_eval(4, 50);
  drop.Forward(false, rng, x, &mask, y_eval);
  EXPECT_EQ(y_eval, x);
}

TEST(LayerNormTest, Gradients) {
  Rng rng(6);
  ParamStore<double> ps;
  LayerNorm<double> ln(&ps, "ln", 7);
  ps.Allocate();
  ln.Init(&ps);
  for (int64_t i = 0; i < ps.size(); ++i) ps.params()[i] += 0.3 * rng.Normal();  // not 1/0
  LayerNormCache<double> cache;
  cache.Allocate(7, 4);
  MatD x = RandomMat(7, 4, rng, 2.0), r = RandomMat(7, 4, rng), y(7, 4), dx = MatD::Zero(7, 4);
  auto loss = [&] {
    ln.Forward(ps, x, &cache, y);
    return Project(r, y);
  };
  loss();
  ln.Backward(ps, &cache, r, dx, &ps);
  ExpectGradMatches("layernorm params", ps.params(), ps.size(), ps.grads(), loss, &ps);
  ExpectGradMatches("layernorm input", x.data(), x.size(), dx.data(), loss);
}

TEST(EmbeddingTest, Gradients) {
  Rng rng(7);
  ParamStore<double> ps;
  Embedding<double> emb(&ps, "emb", 5, 3);
  ps.Allocate();
  emb.Init(&ps, rng);
  const int32_t idx[6] = {0, 3, 3, 4, 1, 3};
  MatD r = RandomMat(3, 6, rng), y(3, 6);
  auto loss = [&] {
    emb.Forward(ps, idx, y);
    return Project(r, y);
  };
  loss();
  emb.Backward(idx, r, &ps);
  ExpectGradMatches("embedding params", ps.params(), ps.size(), ps.grads(), loss, &ps);
  const int32_t bad[1] = {5};
  MatD y1(3, 1);
  EXPECT_THROW(emb.Forward(ps, bad, y1), Error);
}

void CheckMlp(Activation act, const char* name) {
  Rng rng(8);
  ParamStore<double> ps;
  Mlp<double> mlp(&ps, "mlp", {4, 6, 5, 3}, act);
  ps.Allocate();
  mlp.Init(&ps, rng);
  MlpCache<double> cache;
  mlp.AllocateCache(&cache, 5);
  MatD x = RandomMat(4, 5, rng), r = RandomMat(3, 5, rng), y(3, 5), dx = MatD::Zero(4, 5);
  auto loss = [&] {
    mlp.Forward(ps, x, &cache, y);
    return Project(r, y);
  };
  loss();
  mlp.Backward(ps, x, &cache, r, dx, &ps);
  ExpectGradMatches(std::string(name) + " params", ps.params(), ps.size(), ps.grads(), loss, &ps);
  ExpectGradMatches(std::string(name) + " input", x.data(), x.size(), dx.data(), loss);
  // Input-gradient-only backward (SAC's actor loss through the critic) gives the same dx.
  MatD dx2 = MatD::Zero(4, 5);
  mlp.Forward(ps, x, &cache, y);
  mlp.Backward(ps, x, &cache, r, dx2, nullptr);
  EXPECT_TRUE(dx2.isApprox(dx, 1e-12));
  // overwrite_grads: the same gradients without zeroing first
  const std::vector<double> want(ps.grads(), ps.grads() + ps.size());
  for (int64_t i = 0; i < ps.size(); ++i) ps.grads()[i] = 123.0;
  mlp.Backward(ps, x, &cache, r, NoInputGrad<double>(), &ps, /*overwrite_grads=*/true);
  for (int64_t i = 0; i < ps.size(); ++i) ASSERT_NEAR(ps.grads()[i], want[i], 1e-12) << i;
  // the split backward (fixed tasks per layer) gives the same gradients
  for (int parts : {1, 2, 3}) {
    for (int64_t i = 0; i < ps.size(); ++i) ps.grads()[i] = -7.0;
    mlp.Forward(ps, x, &cache, y);
    mlp.BackwardSplit(ps, x, &cache, r, &ps, parts, [](int n, auto&& f) {
      for (int k = n; k-- > 0;) f(k);  // any order
    });
    for (int64_t i = 0; i < ps.size(); ++i)
      ASSERT_NEAR(ps.grads()[i], want[i], 1e-12) << "parts " << parts << " index " << i;
  }
}

TEST(MlpTest, GradientsRelu) { CheckMlp(Activation::kRelu, "mlp relu"); }
TEST(MlpTest, GradientsTanh) { CheckMlp(Activation::kTanh, "mlp tanh"); }
TEST(MlpTest, GradientsGelu) { CheckMlp(Activation::kGelu, "mlp gelu"); }

// Gradients of a token layer (CausalSelfAttention or GptBlock: the same Forward, Backward and
// AllocateCache) that outputs `lay`'s tokens of B sequences of T; for a strided layout without
// dropout also outputs equal to the full layout's at those tokens.
template <typename Layer, typename Cache>
void CheckTokenLayer(const std::string& what, const Layer& layer, ParamStore<double>& ps, int B,
                     int T, QueryLayout lay, bool dropout, Rng& rng, uint64_t drop_seed) {
  const int C = layer.channels(), Tq = lay.Count(T);
  Cache cache;
  layer.AllocateCache(&cache, B, T, lay);
  MatD x = RandomMat(C, B * T, rng), r = RandomMat(C, B * Tq, rng), y(C, B * Tq);
  MatD dx = MatD::Zero(C, B * T);
  auto loss = [&] {
    Rng fixed(drop_seed);
    layer.Forward(ps, x, dropout, fixed, &cache, y);
    return Project(r, y);
  };
  loss();
  layer.Backward(ps, x, &cache, r, dx, &ps);
  const std::string name = what + " stride=" + std::to_string(lay.stride);
  ExpectGradMatches(name + " params", ps.params(), ps.size(), ps.grads(), loss, &ps);
  ExpectGradMatches(name + " input", x.data(), x.size(), dx.data(), loss);
  if (lay.full() || dropout) return;
  loss();  // y again: the checks left it at a perturbed point
  Cache full;
  layer.AllocateCache(&full, B, T);
  MatD yf(C, B * T);
  layer.Forward(ps, x, false, rng, &full, yf);
  for (int b = 0; b < B; ++b)
    for (int i = 0; i < Tq; ++i)
      for (int ch = 0; ch < C; ++ch)
        EXPECT_NEAR(y(ch, b * Tq + i), yf(ch, b * T + lay.Pos(i)), 1e-12) << b << " " << i;
}

// Attention whose queries are `lay`'s tokens (AFDT's last block asks every other token).
void CheckAttention(int NH, double pdrop, QueryLayout lay = {}) {
  Rng rng(lay.full() ? 9 : 21);
  ParamStore<double> ps;
  CausalSelfAttention<double> attn(&ps, "attn", 8, NH, pdrop, pdrop);
  ps.Allocate();
  attn.Init(&ps, rng);
  CheckTokenLayer<CausalSelfAttention<double>, AttentionCache<double>>(
      "attention NH=" + std::to_string(NH) + " p=" + std::to_string(pdrop), attn, ps, 2,
      lay.full() ? 5 : 6, lay, pdrop > 0, rng, 11);
}

constexpr QueryLayout kEveryOther{.stride = 2, .offset = 1};
TEST(AttentionTest, StridedQueriesGradients) { CheckAttention(2, 0.0, kEveryOther); }
TEST(AttentionTest, StridedQueriesGradientsWithDropout) { CheckAttention(2, 0.2, kEveryOther); }

TEST(AttentionTest, GradientsOneHead) { CheckAttention(1, 0.0); }
TEST(AttentionTest, GradientsTwoHeads) { CheckAttention(2, 0.0); }
TEST(AttentionTest, GradientsWithDropout) { CheckAttention(2, 0.2); }

// Changing token t never changes outputs at positions < t; it does change position t.
TEST(AttentionTest, Causal) {
  const int C = 8, B = 2, T = 6;
  Rng rng(10);
  ParamStore<double> ps;
  CausalSelfAttention<double> attn(&ps, "attn", C, 2, 0.0, 0.0);
  ps.Allocate();
  attn.Init(&ps, rng);
  AttentionCache<double> cache;
  attn.AllocateCache(&cache, B, T);
  MatD x = RandomMat(C, B * T, rng), y0(C, B * T), y1(C, B * T);
  attn.Forward(ps, x, false, rng, &cache, y0);
  for (int t = 0; t < T; ++t) {
    MatD x1 = x;
    x1.col(1 * T + t) += RandomMat(C, 1, rng);  // perturb token t of sequence 1
    attn.Forward(ps, x1, false, rng, &cache, y1);
    for (int s = 0; s < T; ++s) {
      const double d0 = (y1.col(s) - y0.col(s)).norm();  // sequence 0 untouched
      const double d1 = (y1.col(T + s) - y0.col(T + s)).norm();
      EXPECT_EQ(d0, 0.0) << "sequence 0 position " << s << " changed by token " << t;
      if (s < t) {
        EXPECT_EQ(d1, 0.0) << "position " << s << " saw future token " << t;
      } else if (s == t) {
        EXPECT_GT(d1, 0.0) << "position " << s << " ignores its own token";
      }
    }
  }
}

// A block that outputs `lay`'s tokens (AFDT's last block), with and without dropout.
void CheckGptBlock(QueryLayout lay) {
  for (double pdrop : {0.0, 0.1}) {
    Rng rng(lay.full() ? 12 : 14);
    ParamStore<double> ps;
    GptBlock<double> block(&ps, "blocks.0", 8, 2, pdrop);
    ps.Allocate();
    block.Init(&ps, rng);
    for (int64_t i = 0; i < ps.size(); ++i) ps.params()[i] += 0.05 * rng.Normal();
    CheckTokenLayer<GptBlock<double>, GptBlockCache<double>>("gpt block p=" + std::to_string(pdrop),
                                                             block, ps, 2, lay.full() ? 4 : 6, lay,
                                                             pdrop > 0, rng, 13);
  }
}

TEST(GptBlockTest, Gradients) { CheckGptBlock({}); }
TEST(GptBlockTest, StridedOutputs) { CheckGptBlock(kEveryOther); }

// Every entry of a dropout mask is 0 or keep, and about p of them are 0 (within ~3 sigma for
// 100k entries at p = 0.1).
void ExpectMaskOfRate(const std::vector<float>& mask, double p, float keep) {
  int64_t dropped = 0;
  for (float m : mask) {
    ASSERT_TRUE(m == 0.0f || m == keep) << m;
    dropped += m == 0.0f;
  }
  EXPECT_NEAR(double(dropped) / double(mask.size()), p, 0.003);
}

// Dropout masks drop at rate p and keep the rest at 1/(1-p); two decisions per 64 bits, so the
// stream advances by ceil(n/2) draws.
TEST(DropoutTest, MaskRateAndStream) {
  Rng rng(5), twin(5);
  std::vector<float> mask(100001);
  DropoutMask<float>(rng, 0.1, 1.0f / 0.9f, mask.data(), int64_t(mask.size()));
  ExpectMaskOfRate(mask, 0.1, 1.0f / 0.9f);
  // entry 2i is decided by the low 32 bits of draw i, entry 2i + 1 by its high 32 bits
  const auto threshold = static_cast<uint64_t>(std::ldexp(0.1, 32));
  for (size_t i = 0; i < mask.size(); i += 2) {
    const uint64_t r = twin.Next();
    ASSERT_EQ(mask[i] == 0.0f, (r & 0xffffffffu) < threshold) << i;
    if (i + 1 < mask.size()) ASSERT_EQ(mask[i + 1] == 0.0f, (r >> 32) < threshold) << i + 1;
  }
  EXPECT_EQ(rng.Next(), twin.Next());
  // every length ends on the same draw count and the same decisions as one long mask
  for (int64_t n : {1, 2, 3, 511, 512, 513, 1025}) {
    Rng a(9), b(9);
    std::vector<float> m(static_cast<size_t>(n));
    DropoutMask<float>(a, 0.5, 2.0f, m.data(), n);
    for (int64_t k = 0; k < (n + 1) / 2; ++k) b.Next();
    EXPECT_EQ(a.Next(), b.Next()) << n;
    std::vector<float> whole(2048);
    Rng c(9);
    DropoutMask<float>(c, 0.5, 2.0f, whole.data(), 2048);
    for (int64_t k = 0; k + 1 < n; ++k) ASSERT_EQ(m[size_t(k)], whole[size_t(k)]) << n << " " << k;
  }
  // p = 0 keeps everything
  DropoutMask<float>(rng, 0.0, 1.0f, mask.data(), 1000);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(mask[i], 1.0f);
}

// DropoutMaskLanes: the same rate and values, 4 * kMaskLanes draws of rng for any length, a
// short mask is the start of a long one, and the vector path (float) makes the decisions the
// element path (double) makes from the same streams.
TEST(DropoutTest, LanesMaskRateStreamAndPaths) {
  Rng rng(5), twin(5);
  std::vector<float> mask(100001);
  DropoutMaskLanes<float>(rng, 0.1, 1.0f / 0.9f, mask.data(), int64_t(mask.size()));
  ExpectMaskOfRate(mask, 0.1, 1.0f / 0.9f);
  for (int k = 0; k < 4 * kMaskLanes; ++k) twin.Next();
  EXPECT_EQ(rng.Next(), twin.Next());
  // entry l of the first 2L is the low half of stream l's first output, entry L + l the high
  Rng seed(5);
  uint64_t st[kMaskLanes][4];
  for (auto& lane : st)
    for (uint64_t& w : lane) w = seed.Next();
  const auto threshold = static_cast<uint64_t>(std::ldexp(0.1, 32));
  for (int l = 0; l < kMaskLanes; ++l) {
    Rng stream;
    stream.set_state({st[l][0], st[l][1], st[l][2], st[l][3]});
    const uint64_t r = stream.Next();
    EXPECT_EQ(mask[size_t(l)] == 0.0f, (r & 0xffffffffu) < threshold) << l;
    EXPECT_EQ(mask[size_t(kMaskLanes + l)] == 0.0f, (r >> 32) < threshold) << l;
  }
  std::vector<float> whole(4099);
  Rng c(9);
  DropoutMaskLanes<float>(c, 0.5, 2.0f, whole.data(), int64_t(whole.size()));
  for (int64_t n : {1, 2, 15, 16, 17, 31, 1025, 4099}) {
    Rng a(9), d(9);
    std::vector<float> m(static_cast<size_t>(n));
    std::vector<double> md(static_cast<size_t>(n));
    DropoutMaskLanes<float>(a, 0.5, 2.0f, m.data(), n);
    DropoutMaskLanes<double>(d, 0.5, 2.0, md.data(), n);
    for (int64_t k = 0; k < n; ++k) {
      ASSERT_EQ(m[size_t(k)], whole[size_t(k)]) << n << " " << k;
      ASSERT_EQ(double(m[size_t(k)]), md[size_t(k)]) << n << " " << k;
    }
  }
  DropoutMaskLanes<float>(rng, 0.0, 1.0f, mask.data(), 1000);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(mask[i], 1.0f);
}

}  // namespace
}  // namespace afb::nn
