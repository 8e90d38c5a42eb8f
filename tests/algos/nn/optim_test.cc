// Adam / AdamW against hand-computed steps; warmup, clipping, Polyak.
#include "algos/nn/optim.h"

#include <gtest/gtest.h>

namespace afb::nn {
namespace {

TEST(AdamTest, TwoStepsByHand) {
  AdamConfig cfg;
  cfg.lr = 0.1;
  Adam<double> adam(cfg, 2);
  double p[2] = {1.0, -2.0};
  const double g1[2] = {0.5, -1.0}, g2[2] = {0.1, 0.3};
  double m[2] = {0, 0}, v[2] = {0, 0}, ref[2] = {1.0, -2.0};
  for (int t = 1; t <= 2; ++t) {
    const double* g = t == 1 ? g1 : g2;
    adam.Step(p, g, cfg.lr);
    for (int i = 0; i < 2; ++i) {
      m[i] = 0.9 * m[i] + 0.1 * g[i];
      v[i] = 0.999 * v[i] + 0.001 * g[i] * g[i];
      const double mh = m[i] / (1 - std::pow(0.9, t)), vh = v[i] / (1 - std::pow(0.999, t));
      ref[i] -= 0.1 * mh / (std::sqrt(vh) + 1e-8);
      EXPECT_NEAR(p[i], ref[i], 1e-12) << "step " << t << " index " << i;
    }
  }
  EXPECT_EQ(adam.step(), 2);
}

TEST(AdamTest, AdamWDecouplesDecay) {
  Adam<double> adamw(AdamWConfig(0.1, 0.5), 1);
  double p = 2.0;
  const double g = 0.0;  // no gradient: only the decay acts (m = v = 0)
  adamw.Step(&p, &g, 0.1);
  EXPECT_NEAR(p, 2.0 * (1 - 0.1 * 0.5), 1e-12);
  AdamConfig l2;
  l2.lr = 0.1;
  l2.weight_decay = 0.5;
  Adam<double> adam(l2, 1);
  double q = 2.0;
  adam.Step(&q, &g, 0.1);  // L2: g = 1.0, so a full lr step of -0.1
  EXPECT_NEAR(q, 1.9, 1e-7);
}

TEST(ScheduleTest, Warmup) {
  EXPECT_DOUBLE_EQ(WarmupLr(1e-4, 0, 10000), 1e-8);
  EXPECT_DOUBLE_EQ(WarmupLr(1e-4, 4999, 10000), 0.5e-4);
  EXPECT_DOUBLE_EQ(WarmupLr(1e-4, 50000, 10000), 1e-4);
}

TEST(ClipTest, GlobalNorm) {
  float g[2] = {3.0f, 4.0f};
  EXPECT_NEAR(ClipGradNorm(g, 2, 1.0), 5.0, 1e-6);
  EXPECT_NEAR(std::hypot(g[0], g[1]), 1.0, 1e-5);
  float h[2] = {0.3f, 0.4f};
  ClipGradNorm(h, 2, 1.0);
  EXPECT_EQ(h[0], 0.3f);  // under the limit: untouched
}

TEST(PolyakTest, MixesParameters) {
  ParamStore<double> a, b;
  a.Add("w", 2, 1);
  b.Add("w", 2, 1);
  a.Allocate();
  b.Allocate();
  a.params()[0] = 1;
  a.params()[1] = 2;
  PolyakUpdate(a, 0.25, &b);
  EXPECT_DOUBLE_EQ(b.params()[0], 0.25);
  EXPECT_DOUBLE_EQ(b.params()[1], 0.5);
  ParamStore<double> c;
  c.Add("v", 2, 1);
  c.Allocate();
  EXPECT_THROW(PolyakUpdate(a, 0.1, &c), Error);
}

}  // namespace
}  // namespace afb::nn
