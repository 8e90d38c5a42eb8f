// AFTT model: discretiser round trip and clamping, value targets, whole-model gradients in double
// (dropout on, replayed stream), the causal + value-token attention mask, weight-decay groups.
#include "algos/planners/aftt_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/algos/nn/grad_check.h"

namespace afb::planners {
namespace {

using nn::testing::ExpectGradMatches;
using MatD = nn::Mat<double>;

TEST(TtDiscretizerTest, RoundTripWithinHalfABinAndClampsOutside) {
  Rng rng(5);
  const int dims = 3, n = 500, V = 100;
  std::vector<float> x(dims * n);
  for (int i = 0; i < n; ++i) {
    x[i * dims + 0] = float(rng.Normal(2.0, 3.0));
    x[i * dims + 1] = float(rng.Uniform(-0.01, 0.01));
    x[i * dims + 2] = 7.0f;  // constant
  }
  const Discretizer d = Discretizer::Fit(x.data(), dims, n, V);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < dims; ++k) {
      const float v = x[i * dims + k];
      const int32_t b = d.Encode(k, v);
      ASSERT_GE(b, 0);
      ASSERT_LT(b, V);
      EXPECT_LE(std::abs(d.Centre(k, b) - v), 0.5 * d.width(k) * (1 + 1e-5) + 1e-6)
          << "point " << i << " dim " << k << " bin " << b;
    }
  // the range ends and beyond
  EXPECT_EQ(d.Encode(0, d.lo()[0]), 0);
  EXPECT_EQ(d.Encode(0, d.hi()[0]), V - 1);
  EXPECT_EQ(d.Encode(0, d.lo()[0] - 100), 0);
  EXPECT_EQ(d.Encode(0, d.hi()[0] + 100), V - 1);
  EXPECT_EQ(d.Encode(2, 7.0f), 0);
  EXPECT_EQ(d.Centre(2, 0), 7.0f);
  EXPECT_THROW(Discretizer({1.f}, {0.f}, 10), Error);
}

TEST(TtModelTest, ValuesAreDiscountedFutureRewards) {
  const float r[3] = {1, 2, 3};
  float v[3];
  DiscountedFutureRewards(r, 3, 0.5, v);
  EXPECT_FLOAT_EQ(v[0], 2 + 0.5f * 3);
  EXPECT_FLOAT_EQ(v[1], 3);
  EXPECT_FLOAT_EQ(v[2], 0);
}

TtConfig Tiny(double dropout) {
  TtConfig c;
  c.state_dim = 2;  // M = 4
  c.bins = 5;
  c.hidden = 8;
  c.layers = 2;
  c.heads = 2;
  c.dropout = dropout;
  c.context_len = 3;  // 12 positions
  return c;
}

TEST(TtModelTest, WholeModelGradientMatchesFiniteDifferences) {
  const TtConfig cfg = Tiny(0.1);
  const int B = 2, T = cfg.seq_len() - 1, V = cfg.bins;
  TtNet<double> net(cfg);
  net.Init(3);
  // larger weights than the 0.02 init, so every path carries gradient
  Rng init(8);
  for (int64_t i = 0; i < net.params().size(); ++i) net.params().params()[i] += 0.3 * init.Normal();
  Rng rng(4);
  std::vector<int32_t> tokens(B * T), targets(B * T);
  for (int i = 0; i < B * T; ++i) {
    tokens[i] = int32_t(rng.UniformInt(V));
    targets[i] = i % 7 == 3 ? -1 : int32_t(rng.UniformInt(V));  // some ignored
  }
  TtCache<double> cache;
  net.AllocateCache(&cache, B, T);
  auto loss = [&] {
    Rng drop(11);
    net.Forward(net.params(), tokens.data(), /*training=*/true, drop, &cache);
    return nn::SoftmaxCrossEntropyLoss<double>(cache.logits, targets.data(),
                                               nn::NoInputGrad<double>());
  };
  loss();
  MatD dlogits = MatD::Zero(V, B * T);
  nn::SoftmaxCrossEntropyLoss<double>(cache.logits, targets.data(), dlogits);
  net.params().ZeroGrad();
  net.Backward(net.params(), dlogits, &cache, &net.params());
  std::vector<double> analytic(net.params().grads(), net.params().grads() + net.params().size());
  ExpectGradMatches("aftt", net.params().params(), net.params().size(), analytic.data(), loss,
                    &net.params(), 1e-6);
}

// The same over a window longer than an attention query block (143 positions: 3 blocks), with
// dropout, so every blocked product of the forward and backward is checked.
TEST(TtModelTest, GradientMatchesFiniteDifferencesAcrossQueryBlocks) {
  TtConfig cfg = Tiny(0.1);
  cfg.context_len = 36;  // 144 positions
  const int T = cfg.seq_len() - 1, V = cfg.bins;
  ASSERT_GT(T, 2 * TtNet<double>::kQueryBlock);
  TtNet<double> net(cfg);
  net.Init(5);
  Rng init(9);
  for (int64_t i = 0; i < net.params().size(); ++i) net.params().params()[i] += 0.3 * init.Normal();
  Rng rng(6);
  std::vector<int32_t> tokens(T), targets(T);
  for (int i = 0; i < T; ++i) {
    tokens[i] = int32_t(rng.UniformInt(V));
    targets[i] = i % 5 == 2 ? -1 : int32_t(rng.UniformInt(V));
  }
  TtCache<double> cache;
  net.AllocateCache(&cache, 1, T);
  auto loss = [&] {
    Rng drop(12);
    net.Forward(net.params(), tokens.data(), /*training=*/true, drop, &cache);
    return nn::SoftmaxCrossEntropyLoss<double>(cache.logits, targets.data(),
                                               nn::NoInputGrad<double>());
  };
  loss();
  MatD dlogits = MatD::Zero(V, T);
  nn::SoftmaxCrossEntropyLoss<double>(cache.logits, targets.data(), dlogits);
  net.params().ZeroGrad();
  net.Backward(net.params(), dlogits, &cache, &net.params());
  std::vector<double> analytic(net.params().grads(), net.params().grads() + net.params().size());
  ExpectGradMatches("aftt blocks", net.params().params(), net.params().size(), analytic.data(),
                    loss, &net.params(), 1e-6);
}

// Position p's logits depend on tokens 0..p only, and never on an earlier value token.
TEST(TtModelTest, AttentionIsCausalAndHidesValueTokens) {
  const TtConfig cfg = Tiny(0.0);
  const int T = cfg.seq_len() - 1, M = cfg.transition_dim();
  TtNet<float> net(cfg);
  net.Init(1);
  Rng init(2);
  for (int64_t i = 0; i < net.params().size(); ++i)
    net.params().params()[i] += 0.3f * init.Normal();
  std::vector<int32_t> tokens(T);
  for (int t = 0; t < T; ++t) tokens[t] = t % cfg.bins;
  TtCache<float> cache;
  net.AllocateCache(&cache, 1, T);
  Rng rng(0);
  net.Forward(net.params(), tokens.data(), false, rng, &cache);
  const nn::Mat<float> base = cache.logits;
  for (int p = 0; p < T; ++p) {
    std::vector<int32_t> changed = tokens;
    changed[p] = (changed[p] + 2) % cfg.bins;
    net.Forward(net.params(), changed.data(), false, rng, &cache);
    for (int q = 0; q < T; ++q) {
      const float diff = (cache.logits.col(q) - base.col(q)).cwiseAbs().maxCoeff();
      const bool value = p % M == M - 1;
      if (q < p || (value && q != p))
        EXPECT_EQ(diff, 0.0f) << "token " << p << " leaked into position " << q;
      else if (q == p || q == p + 1)
        EXPECT_GT(diff, 1e-6f) << "token " << p << " does not reach position " << q;
    }
  }
}

TEST(TtModelTest, WeightDecayGroupsFollowTheReference) {
  EXPECT_TRUE(TtNet<float>::Decayed("blocks.0.attn.query.weight"));
  EXPECT_TRUE(TtNet<float>::Decayed("blocks.3.mlp.2.weight"));
  EXPECT_TRUE(TtNet<float>::Decayed("head.4.weight"));
  EXPECT_FALSE(TtNet<float>::Decayed("blocks.0.attn.query.bias"));
  EXPECT_FALSE(TtNet<float>::Decayed("blocks.0.ln1.weight"));
  EXPECT_FALSE(TtNet<float>::Decayed("ln_f.weight"));
  EXPECT_FALSE(TtNet<float>::Decayed("tok_emb.weight"));
  EXPECT_FALSE(TtNet<float>::Decayed("pos_emb"));
  // every parameter has a name the groups know
  TtConfig c;
  c.state_dim = 17;
  TtNet<float> net(c);
  int64_t decayed = 0;
  for (const auto& e : net.params().entries())
    if (TtNet<float>::Decayed(e.name)) decayed += e.slice.size();
  // 4 blocks x (4 C^2 + 8 C^2) + 19 heads x 100 x 128
  EXPECT_EQ(decayed, 4 * 12 * 128 * 128 + 19 * 100 * 128);
}

}  // namespace
}  // namespace afb::planners
