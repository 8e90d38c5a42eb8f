// AfdtNet: whole-model gradients in double (AFDT and AF-Imitation, dropout on with a replayed
// stream), the causal mask, Δ-state targets, parameter file round trip.
#include "algos/planners/afdt_model.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "algos/nn/serialize.h"
#include "tests/algos/nn/grad_check.h"

namespace afb::planners {
namespace {

using nn::testing::ExpectGradMatches;
using nn::testing::RandomMat;
using MatD = nn::Mat<double>;

AfdtConfig Tiny(bool use_rtg, double dropout) {
  AfdtConfig c;
  c.state_dim = 3;
  c.hidden = 8;
  c.blocks = 2;
  c.heads = 2;
  c.dropout = dropout;
  c.context_len = 4;
  c.max_timestep = 16;
  c.use_rtg = use_rtg;
  return c;
}

void CheckWholeModelGradient(bool use_rtg) {
  const AfdtConfig cfg = Tiny(use_rtg, 0.1);
  const int B = 2, S = cfg.context_len, D = cfg.state_dim;
  AfdtNet<double> net(cfg);
  net.Init(7);
  Rng rng(3);
  const MatD states = RandomMat(D, B * S, rng);
  const MatD rtg = RandomMat(1, B * S, rng);
  std::vector<int32_t> ts = {0, 1, 2, 3, 5, 6, 7, 8};
  const MatD R = RandomMat(D, B * S, rng);  // loss = sum(R .* pred)
  AfdtCache<double> cache;
  net.AllocateCache(&cache, B, S);
  // the same dropout masks at every evaluation: a fresh stream with a fixed seed
  auto loss = [&] {
    Rng drop(11);
    net.Forward(net.params(), states, rtg, ts.data(), /*training=*/true, drop, &cache);
    return nn::testing::Project(R, cache.pred);
  };
  loss();
  net.params().ZeroGrad();
  net.Backward(net.params(), states, rtg, ts.data(), R, &cache, &net.params());
  std::vector<double> analytic(net.params().grads(), net.params().grads() + net.params().size());
  ExpectGradMatches(use_rtg ? "afdt" : "imi", net.params().params(), net.params().size(),
                    analytic.data(), loss, &net.params(), 1e-6);
}

TEST(AfdtModelTest, WholeModelGradientMatchesFiniteDifferences) { CheckWholeModelGradient(true); }
TEST(AfdtModelTest, ImitationGradientMatchesFiniteDifferences) { CheckWholeModelGradient(false); }

TEST(AfdtModelTest, ParameterNamesAndCountFollowTheReference) {
  AfdtConfig c;
  c.state_dim = 4;
  c.blocks = 1;
  AfdtNet<float> net(c);
  // facts.md §1.4: maze2d AFDT (1 block, d = 4) has ~724,615 parameters including the unused
  // action (128*2+2) and rtg (128+1) heads, which afbench does not build.
  EXPECT_EQ(net.params().size(), 724615 - (128 * 2 + 2) - (128 + 1));
  EXPECT_NO_THROW(net.params().Find("transformer.0.attention.q_net.weight"));
  EXPECT_NO_THROW(net.params().Find("embed_timestep.weight"));
  EXPECT_NO_THROW(net.params().Find("predict_state.bias"));
  EXPECT_NO_THROW(net.params().Find("embed_rtg.weight"));
  c.use_rtg = false;
  AfdtNet<float> imi(c);
  EXPECT_THROW(imi.params().Find("embed_rtg.weight"), Error);
}

// Changing step j's inputs leaves every prediction before j unchanged, and changes j's.
TEST(AfdtModelTest, CausalMaskHidesLaterTokens) {
  const AfdtConfig cfg = Tiny(true, 0.0);
  const int S = cfg.context_len, D = cfg.state_dim;
  AfdtNet<double> net(cfg);
  net.Init(5);
  Rng rng(1), unused(0);
  MatD states = RandomMat(D, S, rng), rtg = RandomMat(1, S, rng);
  std::vector<int32_t> ts = {0, 1, 2, 3};
  AfdtCache<double> cache;
  net.AllocateCache(&cache, 1, S);
  net.Forward(net.params(), states, rtg, ts.data(), false, unused, &cache);
  const MatD base = cache.pred;
  for (int j = 0; j < S; ++j)
    for (int which = 0; which < 2; ++which) {  // 0: state token, 1: RTG token of step j
      MatD s2 = states, r2 = rtg;
      if (which == 0)
        s2.col(j).array() += 1.0;
      else
        r2(0, j) += 1.0;
      net.Forward(net.params(), s2, r2, ts.data(), false, unused, &cache);
      for (int k = 0; k < j; ++k)
        EXPECT_EQ((cache.pred.col(k) - base.col(k)).norm(), 0.0) << "step " << k << " saw " << j;
      EXPECT_GT((cache.pred.col(j) - base.col(j)).norm(), 1e-6) << "step " << j;
    }
}

// Part A: target = (Δraw - μΔ)/σΔ from normalised states; invalid past the mask or the window.
TEST(AfdtModelTest, DeltaTargetsUseTheConsistentTransform) {
  const int D = 1, B = 1, S = 3;
  const float std[] = {2.f}, dmean[] = {0.5f}, dstd[] = {4.f};
  const float states[] = {0.f, 1.f, 3.f};  // normalised: raw deltas 2, 4
  const float mask[] = {1.f, 1.f, 0.f};
  nn::Mat<float> target(D, S), valid(1, S);
  DeltaTargets<float>(D, B, S, states, mask, std, dmean, dstd, target, valid);
  EXPECT_FLOAT_EQ(target(0, 0), (2.f - 0.5f) / 4.f);
  EXPECT_EQ(valid(0, 0), 1.f);
  EXPECT_EQ(valid(0, 1), 0.f);  // step 2 is padding
  EXPECT_EQ(valid(0, 2), 0.f);  // last step has no next state
}

TEST(AfdtModelTest, ParamsRoundTripThroughAFile) {
  AfdtConfig c = Tiny(true, 0.1);
  AfdtNet<float> a(c), b(c);
  a.Init(1);
  b.Init(2);
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("afdt_model_test_" + std::to_string(::getpid()) + ".afbp"))
                               .string();
  nn::SaveParams(path, c.Describe(), a.params());
  nn::LoadParams(path, c.Describe(), &b.params());
  for (int64_t i = 0; i < a.params().size(); ++i)
    ASSERT_EQ(a.params().params()[i], b.params().params()[i]) << i;
  AfdtConfig other = c;
  other.blocks = 3;
  EXPECT_THROW(nn::LoadParams(path, other.Describe(), &b.params()), Error);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace afb::planners
