// AfdtPlanner: incremental (key/value-cached) planning equals recomputing the window, through
// window slides and per-env resets, for AFDT and AF-Imitation, 1 and 3 blocks, 1 and 2 threads.
#include "algos/planners/afdt_planner.h"

#include <gtest/gtest.h>

#include <cmath>

namespace afb::planners {
namespace {

PlannerStats Stats(int D) {
  PlannerStats s;
  for (int d = 0; d < D; ++d) {
    s.state_mean.push_back(0.1f * d);
    s.state_std.push_back(1.0f + 0.2f * d);
    s.delta_mean.push_back(0.01f * d);
    s.delta_std.push_back(0.5f + 0.1f * d);
  }
  s.rtg_target = 50;
  s.rtg_scale = 10;
  return s;
}

struct Case {
  bool use_rtg;
  int blocks;
  int threads;
  int envs = 3;
  int token_parts = 0;  // 0: auto (2 parts for a single env)
};

class IncrementalTest : public ::testing::TestWithParam<Case> {};

TEST_P(IncrementalTest, MatchesFullRecomputeThroughSlidesAndResets) {
  const Case p = GetParam();
  AfdtConfig c;
  c.state_dim = 5;
  c.hidden = 32;
  c.blocks = p.blocks;
  c.heads = 2;
  c.context_len = 4;  // slides after 4 steps
  c.max_timestep = 64;
  c.use_rtg = p.use_rtg;
  auto net = std::make_shared<AfdtNet<float>>(c);
  net->Init(9);
  const int N = p.envs, D = c.state_dim;
  AfdtPlannerOptions inc_opt, full_opt;
  inc_opt.threads = p.threads;
  inc_opt.token_parts = p.token_parts;
  full_opt.incremental = false;
  AfdtPlanner inc(net, Stats(D), inc_opt), full(net, Stats(D), full_opt);
  inc.Allocate(N);
  full.Allocate(N);
  Rng rng(4);
  std::vector<float> obs(D * N), goal_inc(D * N), goal_full(D * N), reward(N);
  double worst = 0;
  for (int step = 0; step < 15; ++step) {
    for (float& o : obs) o = float(rng.Normal());
    inc.Plan(obs.data(), goal_inc.data());
    full.Plan(obs.data(), goal_full.data());
    for (int i = 0; i < D * N; ++i) {
      const double err = std::abs(goal_inc[i] - goal_full[i]);
      worst = std::max(worst, err);
      ASSERT_LT(err, 2e-4) << "step " << step << " env " << i / D << " dim " << i % D;
    }
    for (float& r : reward) r = float(rng.Uniform(0, 2));
    inc.Observe(obs.data(), reward.data());
    full.Observe(obs.data(), reward.data());
    // env 1 restarts at step 6, env 2 at step 9 (env 0 at step 9 when it is the only one)
    if (step == 6 || step == 9) {
      std::vector<uint8_t> mask(N, 0);
      mask[std::min(step == 6 ? 1 : 2, N - 1)] = 1;
      inc.Reset(mask);
      full.Reset(mask);
    }
  }
  RecordProperty("worst_abs_error", std::to_string(worst));
}

INSTANTIATE_TEST_SUITE_P(Variants, IncrementalTest,
                         ::testing::Values(Case{true, 1, 1}, Case{true, 3, 1}, Case{false, 3, 1},
                                           Case{false, 1, 1}, Case{true, 3, 2},
                                           // one env: its columns in two parts
                                           Case{true, 3, 1, 1}, Case{true, 3, 2, 1},
                                           Case{true, 1, 2, 1}, Case{false, 3, 2, 3, 3}));

// A small initialised AFDT (max timestep 64).
std::shared_ptr<AfdtNet<float>> SmallNet(int state_dim, int hidden, int blocks, int heads,
                                         int context_len, uint64_t seed, bool use_rtg = true) {
  AfdtConfig c;
  c.use_rtg = use_rtg;
  c.state_dim = state_dim;
  c.hidden = hidden;
  c.blocks = blocks;
  c.heads = heads;
  c.context_len = context_len;
  c.max_timestep = 64;
  auto net = std::make_shared<AfdtNet<float>>(c);
  net->Init(seed);
  return net;
}

// Token parts are fixed by the env count, not the threads: the same goals bit for bit at 1 and
// 2 threads, for one env (two parts) and for three (groups).
TEST(AfdtPlannerTest, ThreadsDoNotChangeTheGoals) {
  const auto net = SmallNet(4, 32, 3, 2, 5, 5);
  for (int N : {1, 3}) {
    AfdtPlannerOptions one, two;
    one.token_parts = two.token_parts = 0;  // auto: two parts for one env
    two.threads = 2;
    AfdtPlanner a(net, Stats(4), one), b(net, Stats(4), two);
    a.Allocate(N);
    b.Allocate(N);
    Rng rng(6);
    std::vector<float> obs(4 * N), ga(4 * N), gb(4 * N), r(N, 0.5f);
    for (int step = 0; step < 12; ++step) {
      for (float& o : obs) o = float(rng.Normal());
      a.Plan(obs.data(), ga.data());
      b.Plan(obs.data(), gb.data());
      ASSERT_EQ(ga, gb) << "N " << N << " step " << step;
      a.Observe(obs.data(), r.data());
      b.Observe(obs.data(), r.data());
    }
  }
}

// The approximate sliding cache is exact until the window first slides, and stays finite after.
TEST(AfdtPlannerTest, SlidingCacheIsExactUntilTheWindowSlides) {
  const auto net = SmallNet(3, 16, 3, 1, 4, 2);
  const AfdtConfig& c = net->config();
  AfdtPlannerOptions approx;
  approx.sliding_cache = true;
  AfdtPlanner exact(net, Stats(3)), fast(net, Stats(3), approx);
  exact.Allocate(2);
  fast.Allocate(2);
  Rng rng(8);
  std::vector<float> obs(6), g1(6), g2(6), r(2, 1.f);
  for (int step = 0; step < 10; ++step) {
    for (float& o : obs) o = float(rng.Normal());
    exact.Plan(obs.data(), g1.data());
    fast.Plan(obs.data(), g2.data());
    for (int i = 0; i < 6; ++i) {
      if (step < c.context_len) {
        EXPECT_NEAR(g1[i], g2[i], 2e-4) << "step " << step;
      }
      EXPECT_TRUE(std::isfinite(g2[i]));
    }
    exact.Observe(obs.data(), r.data());
    fast.Observe(obs.data(), r.data());
  }
}

// A return-to-go target in the options replaces the file's: the stats' own value gives the same
// goals bit for bit, another value other goals (AFDT reads it; AF-Imitation has no return input).
TEST(AfdtPlannerTest, RtgTargetOptionReplacesTheFilesTarget) {
  for (bool use_rtg : {true, false}) {
    const auto net = SmallNet(3, 16, 1, 1, 4, 2, use_rtg);
    AfdtPlannerOptions same, other;
    same.rtg_target = Stats(3).rtg_target;
    other.rtg_target = 3;
    AfdtPlanner base(net, Stats(3)), a(net, Stats(3), same), b(net, Stats(3), other);
    for (AfdtPlanner* p : {&base, &a, &b}) p->Allocate(2);
    Rng rng(9);
    std::vector<float> obs(6), g0(6), ga(6), gb(6), r(2, 1.f);
    bool differs = false;
    for (int step = 0; step < 6; ++step) {
      for (float& o : obs) o = float(rng.Normal());
      base.Plan(obs.data(), g0.data());
      a.Plan(obs.data(), ga.data());
      b.Plan(obs.data(), gb.data());
      ASSERT_EQ(g0, ga) << "step " << step;
      differs = differs || g0 != gb;
      for (AfdtPlanner* p : {&base, &a, &b}) p->Observe(obs.data(), r.data());
    }
    EXPECT_EQ(differs, use_rtg);
  }
}

TEST(AfdtPlannerTest, FirstStepGoalIsObsPlusDenormalisedPrediction) {
  AfdtConfig c;
  c.state_dim = 2;
  c.hidden = 8;
  c.blocks = 1;
  c.context_len = 3;
  c.max_timestep = 8;
  auto net = std::make_shared<AfdtNet<float>>(c);
  net->Init(1);
  const PlannerStats s = Stats(2);
  AfdtPlanner planner(net, s);
  planner.Allocate(1);
  const float obs[] = {0.3f, -0.7f};
  float goal[2];
  planner.Plan(obs, goal);
  for (int d = 0; d < 2; ++d)
    EXPECT_FLOAT_EQ(goal[d],
                    obs[d] + planner.last_prediction()(d, 0) * s.delta_std[d] + s.delta_mean[d]);
}

TEST(AfdtPlannerTest, ObserveWithoutPlanIsAnError) {
  AfdtConfig c;
  c.state_dim = 2;
  c.hidden = 8;
  c.blocks = 1;
  c.context_len = 3;
  c.max_timestep = 8;
  AfdtPlanner planner(std::make_shared<AfdtNet<float>>(c), Stats(2));
  planner.Allocate(2);
  const float obs[4] = {}, r[2] = {};
  EXPECT_THROW(planner.Observe(obs, r), Error);
}

}  // namespace
}  // namespace afb::planners
