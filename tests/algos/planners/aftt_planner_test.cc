// TtPlanner: beam search on a model with known logits finds the known best plan (and a narrow
// beam the known myopic one); beam 1 x expansion 1 equals greedy decoding by full recompute;
// sampled plans agree with recomputed logits and scores (cached = uncached); plans stay inside
// the data's bounds; same seed = same plans at any thread count; state save/load round trip.
#include "algos/planners/aftt_planner.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <new>

namespace afb::planners {
namespace {

// A network whose logits depend only on the current token: blocks are identities (zero output
// projections), no position table, token (type m, bin b) embeds as e_{2i} - e_{2i+1}
// (i = m*V + b), so the final LayerNorm gives sqrt(C/2) (e_{2i} - e_{2i+1}) and head m row u
// reads logits[u] = G[i][u] from column 2i.
std::shared_ptr<TtNet<float>> MarkovNet(const TtConfig& c,
                                        const std::vector<std::vector<float>>& G) {
  auto net = std::make_shared<TtNet<float>>(c);
  net->Init(0);
  auto& ps = net->params();
  std::fill(ps.params(), ps.params() + ps.size(), 0.0f);
  for (const auto& b : net->blocks()) {
    b.ln1.Init(&ps);
    b.ln2.Init(&ps);
  }
  net->ln_f().Init(&ps);
  const int V = c.bins, M = c.transition_dim(), C = c.hidden;
  auto tab = ps.Param(net->tok_emb().weight());
  const float norm = std::sqrt(C / 2.0f);
  for (int i = 0; i < V * M; ++i) {
    tab(2 * i, i) = 1;
    tab(2 * i + 1, i) = -1;
    auto w = ps.Param(net->heads()[i / V].weight());
    for (int u = 0; u < V; ++u) w(u, 2 * i) = G[i][u] / norm;
  }
  return net;
}

// D = 1, V = 4 bins. State bin b -> reward bin b; reward bin r -> value bin f(r); any value ->
// a uniform next state. Reward centres b + 0.5, value centres 5, 15, 25, 35; gamma 0.5.
// Step-1 scores r + gamma V favour state 0 (0.5 + 17.5); over two steps (3, 0) is best:
// 3.5 + 0.5 * 0.5 + 0.25 * 35 = 12.5. Beams are not deduplicated (as in TT), so the beam must
// be wide enough to keep some state-3 candidates past the ~16 copies of state 0.
TEST(TtPlannerTest, FindsTheKnownBestPlanOfAKnownModel) {
  TtConfig c;
  c.state_dim = 1;
  c.bins = 4;
  c.hidden = 24;  // 2 * V * M
  c.layers = 1;
  c.heads = 2;
  c.dropout = 0;
  c.context_len = 10;
  const int V = 4, f[4] = {3, 0, 0, 1};
  std::vector<std::vector<float>> G(12, std::vector<float>(V, 0.f));
  for (int b = 0; b < V; ++b)
    for (int u = 0; u < V; ++u) {
      G[0 * V + b][u] = u == b ? 12.f : -12.f;     // state -> reward
      G[1 * V + b][u] = u == f[b] ? 12.f : -12.f;  // reward -> value
      G[2 * V + b][u] = 0.f;                       // value -> uniform state
    }
  auto net = MarkovNet(c, G);
  Discretizer disc({0.f, 0.f, 0.f}, {4.f, 4.f, 40.f}, V);
  auto plan = [&](int beam, int expand) {
    TtPlannerOptions o;
    o.search.beam_width = beam;
    o.search.expansion = expand;
    o.search.horizon = 2;
    o.search.top_k_state = 4;
    o.discount = 0.5;
    o.seed = 3;
    TtPlanner p(net, disc, {1.f}, o);
    p.Allocate(1);
    const float obs = 1.2f;
    float goal = 0;
    p.Plan(&obs, &goal);
    return std::make_tuple(goal, p.LastBestPlan(0), p.LastBestScore(0));
  };
  const auto [goal, best, score] = plan(32, 2);
  EXPECT_FLOAT_EQ(goal, 3.5f);
  ASSERT_EQ(best.size(), 6u);
  EXPECT_EQ(best[0], 3);  // s1, r1, V1
  EXPECT_EQ(best[1], 3);
  EXPECT_EQ(best[2], 1);
  EXPECT_EQ(best[3], 0);  // s2, r2, V2
  EXPECT_EQ(best[4], 0);
  EXPECT_EQ(best[5], 3);
  EXPECT_NEAR(score, 12.5, 1e-3);
  // one beam keeps step 1's best (state 0): (0, 0), 0.5 + 0.25 + 8.75
  const auto [goal1, best1, score1] = plan(1, 64);
  EXPECT_FLOAT_EQ(goal1, 0.5f);
  EXPECT_EQ(best1[3], 0);
  EXPECT_NEAR(score1, 9.5, 1e-3);
}

// A random network with weights large enough that logits are well separated.
std::shared_ptr<TtNet<float>> RandomNet(const TtConfig& c, uint64_t seed) {
  auto net = std::make_shared<TtNet<float>>(c);
  net->Init(seed);
  Rng rng(seed + 1);
  auto& ps = net->params();
  for (int64_t i = 0; i < ps.size(); ++i) ps.params()[i] += float(0.3 * rng.Normal());
  return net;
}

TtConfig SmallConfig() {
  TtConfig c;
  c.state_dim = 3;  // M = 5
  c.bins = 8;
  c.hidden = 16;
  c.layers = 2;
  c.heads = 2;
  c.dropout = 0.1;  // eval mode: unused
  c.context_len = 6;
  return c;
}

Discretizer SmallDisc() {
  return Discretizer({-1.f, -2.f, 0.f, 0.f, -5.f}, {1.f, 2.f, 3.f, 1.f, 5.f}, 8);
}

// Logits of the token after `seq` by a full forward (no cache).
std::vector<float> FullLogits(const TtNet<float>& net, const std::vector<int32_t>& seq) {
  TtCache<float> cache;
  net.AllocateCache(&cache, 1, int(seq.size()));
  Rng rng(0);
  net.Forward(net.params(), seq.data(), false, rng, &cache);
  const auto col = cache.logits.col(int(seq.size()) - 1);
  return std::vector<float>(col.data(), col.data() + col.size());
}

double Expectation(const std::vector<float>& lg, const Discretizer& d, int dim) {
  const float mx = *std::max_element(lg.begin(), lg.end());
  double s = 0, ex = 0;
  for (size_t i = 0; i < lg.size(); ++i) {
    const double p = std::exp(double(lg[i] - mx));
    s += p;
    ex += p * d.Centre(dim, int32_t(i));
  }
  return ex / s;
}

// Rank of token t among the logits (0 = the largest).
int Rank(const std::vector<float>& lg, int32_t t) {
  int r = 0;
  for (size_t i = 0; i < lg.size(); ++i) r += lg[i] > lg[t] || (lg[i] == lg[t] && int(i) < t);
  return r;
}

// Replays a plan with full recomputes: every token's rank below the allowed top-k, and the score.
void CheckAgainstFullRecompute(const TtNet<float>& net, const Discretizer& disc, const TtPlanner& p,
                               int e, int top_k_state, int top_k_reward) {
  const TtConfig& c = net.config();
  const int D = c.state_dim, M = c.transition_dim(), H = p.options().search.horizon;
  const double gamma = p.options().discount;
  std::vector<int32_t> seq = p.LastPrefix(e);
  ASSERT_EQ(int(seq.size()) % M, 0);
  // the prefix's sampled reward and value (top-k_reward) given the tokens before them
  for (int k : {D, D + 1}) {
    const std::vector<int32_t> before(seq.begin(), seq.end() - (M - k));
    EXPECT_LT(Rank(FullLogits(net, before), seq[seq.size() - (M - k)]), top_k_reward)
        << "prefix token " << k;
  }
  const std::vector<int32_t> plan = p.LastBestPlan(e);
  ASSERT_EQ(int(plan.size()), H * M);
  double ret = 0, score = 0;
  for (int h = 1; h <= H; ++h)
    for (int k = 0; k < M; ++k) {
      const std::vector<float> lg = FullLogits(net, seq);
      const int32_t t = plan[(h - 1) * M + k];
      EXPECT_LT(Rank(lg, t), k < D ? top_k_state : top_k_reward)
          << "env " << e << " step " << h << " token " << k;
      if (k == D) ret += std::pow(gamma, h - 1) * Expectation(lg, disc, D);
      if (k == D + 1) score = ret + std::pow(gamma, h) * Expectation(lg, disc, D + 1);
      seq.push_back(t);
    }
  EXPECT_NEAR(p.LastBestScore(e), score, 1e-4 * (1 + std::abs(score))) << "env " << e;
}

// Beam 1 x expansion 1 with top-1 sampling is greedy decoding; through history growth, window
// slides and a reset, for 2 envs.
TEST(TtPlannerTest, BeamOneExpansionOneIsGreedyDecoding) {
  const TtConfig c = SmallConfig();
  auto net = RandomNet(c, 4);
  const Discretizer disc = SmallDisc();
  TtPlannerOptions o;
  o.search.beam_width = 1;
  o.search.expansion = 1;
  o.search.horizon = 2;  // context 6 - 1 - 2 = 3 past transitions
  o.search.top_k_state = 1;
  o.top_k_reward = 1;
  TtPlanner p(net, disc, {1.f, 1.f, 1.f}, o);
  const int N = 2, D = 3;
  p.Allocate(N);
  Rng rng(7);
  std::vector<float> obs(D * N), goal(D * N), reward(N);
  for (int step = 0; step < 7; ++step) {
    for (float& x : obs) x = float(rng.Uniform(-1, 2));
    p.Plan(obs.data(), goal.data());
    for (int e = 0; e < N; ++e) CheckAgainstFullRecompute(*net, disc, p, e, 1, 1);
    for (float& r : reward) r = float(rng.Uniform(-5, 5));
    p.Observe(obs.data(), reward.data());
    if (step == 4) p.Reset(std::vector<uint8_t>{0, 1});
  }
}

// Sampled plans of a real beam: every token allowed by the recomputed logits, scores equal.
TEST(TtPlannerTest, CachedBeamSearchAgreesWithFullRecompute) {
  const TtConfig c = SmallConfig();
  auto net = RandomNet(c, 5);
  const Discretizer disc = SmallDisc();
  TtPlannerOptions o;
  o.search.beam_width = 4;
  o.search.expansion = 3;
  o.search.horizon = 3;
  o.search.top_k_state = 3;
  o.top_k_reward = 2;
  o.threads = 2;
  o.groups = 2;  // 36 candidate columns: env 1's are split between the groups
  TtPlanner p(net, disc, {1.f, 1.f, 1.f}, o);
  const int N = 3, D = 3;
  p.Allocate(N);
  Rng rng(9);
  std::vector<float> obs(D * N), goal(D * N), reward(N);
  for (int step = 0; step < 5; ++step) {
    for (float& x : obs) x = float(rng.Uniform(-3, 4));  // partly outside the bins: clamped
    p.Plan(obs.data(), goal.data());
    for (int e = 0; e < N; ++e) {
      CheckAgainstFullRecompute(*net, disc, p, e, 3, 2);
      for (int d = 0; d < D; ++d) {
        EXPECT_GE(goal[e * D + d], disc.lo()[d]) << "env " << e << " dim " << d;
        EXPECT_LE(goal[e * D + d], disc.hi()[d]) << "env " << e << " dim " << d;
      }
    }
    for (float& r : reward) r = float(rng.Uniform(-5, 5));
    p.Observe(obs.data(), reward.data());
  }
}

// Goals of `steps` plans with fixed inputs.
std::vector<float> RunPlans(TtPlanner* p, int steps, uint64_t input_seed, int N) {
  const int D = p->obs_dim();
  Rng rng(input_seed);
  std::vector<float> obs(D * N), goal(D * N), reward(N), out;
  for (int step = 0; step < steps; ++step) {
    for (float& x : obs) x = float(rng.Uniform(-1, 2));
    p->Plan(obs.data(), goal.data());
    out.insert(out.end(), goal.begin(), goal.end());
    for (float& r : reward) r = float(rng.Uniform(-5, 5));
    p->Observe(obs.data(), reward.data());
  }
  return out;
}

TEST(TtPlannerTest, SameSeedSamePlansAtAnyThreadCount) {
  const TtConfig c = SmallConfig();
  auto net = RandomNet(c, 6);
  TtPlannerOptions o;
  o.search.beam_width = 5;
  o.search.expansion = 2;
  o.search.horizon = 2;
  o.search.top_k_state = 4;
  o.seed = 11;
  o.groups = 3;
  auto goals = [&](int threads, uint64_t seed) {
    TtPlannerOptions oo = o;
    oo.threads = threads;
    oo.seed = seed;
    TtPlanner p(net, SmallDisc(), {1.f, 1.f, 1.f}, oo);
    p.Allocate(3);
    return RunPlans(&p, 6, 1, 3);
  };
  const std::vector<float> a = goals(1, 11);
  EXPECT_EQ(a, goals(1, 11));
  EXPECT_EQ(a, goals(2, 11));
  EXPECT_NE(a, goals(1, 12));
}

// A random model at the locomotion size (17 dims, 4 layers x 128) with its discretiser (the
// 17 state dims, reward and value in [-2, 2], 100 bins).
std::pair<std::shared_ptr<const TtNet<float>>, Discretizer> FullSizeModel() {
  TtConfig c;
  c.state_dim = 17;
  std::vector<float> lo(19, -2.f), hi(19, 2.f);
  return {RandomNet(c, 3), Discretizer(lo, hi, 100)};
}

// The same at the locomotion size (17 dims, 4 x 128), where GEMMs are blocked.
TEST(TtPlannerTest, SamePlansAtAnyThreadCountAtFullSize) {
  const auto [net, disc] = FullSizeModel();
  TtPlannerOptions o;
  o.search.beam_width = 8;
  o.search.expansion = 2;
  o.search.horizon = 3;
  o.groups = 2;
  auto goals = [&](int threads) {
    TtPlannerOptions oo = o;
    oo.threads = threads;
    TtPlanner p(net, disc, std::vector<float>(17, 1.f), oo);
    p.Allocate(2);
    return RunPlans(&p, 3, 1, 2);
  };
  EXPECT_EQ(goals(1), goals(2));
}

// 16-bit weights (TtPlannerOptions::weights): plans are deterministic for a seed and thread
// count independent and stay inside the data's bounds. How far they move from fp32's: the
// printed fractions of goal bins equal to fp32's on the same inputs, for the quick preset's
// sampled search (one flipped sample or beam ranking changes a whole goal) and for greedy
// decoding (beam 1, top-1: the argmax of each dimension's logits).
TEST(TtPlannerTest, SixteenBitWeightsPlanDeterministicallyAndCloseToFp32) {
  const auto [net, disc] = FullSizeModel();
  TtPlannerOptions o;
  o.search.beam_width = 4;
  o.search.expansion = 1;
  o.search.horizon = 2;
  o.search.context_transitions = 2;
  o.search.replan_every = 1;
  o.groups = 2;
  auto goals = [&](nn::WeightFormat w, int threads, bool greedy) {
    TtPlannerOptions oo = o;
    oo.search.weights = w;
    oo.threads = threads;
    if (greedy) {
      oo.search.beam_width = 1;
      oo.search.top_k_state = 1;
    }
    TtPlanner p(net, disc, std::vector<float>(17, 1.f), oo);
    p.Allocate(2);
    return RunPlans(&p, 8, 1, 2);
  };
  for (bool greedy : {false, true}) {
    const std::vector<float> ref = goals(nn::WeightFormat::kFp32, 1, greedy);
    for (nn::WeightFormat w : {nn::WeightFormat::kBf16, nn::WeightFormat::kFp16}) {
      const std::vector<float> a = goals(w, 1, greedy);
      EXPECT_EQ(a, goals(w, 1, greedy)) << nn::WeightFormatName(w);
      EXPECT_EQ(a, goals(w, 2, greedy)) << nn::WeightFormatName(w);
      ASSERT_EQ(a.size(), ref.size());
      int same = 0;
      for (size_t i = 0; i < a.size(); ++i) {
        const int d = int(i % 17);
        EXPECT_GE(a[i], disc.lo()[d]);
        EXPECT_LE(a[i], disc.hi()[d]);
        same += disc.Encode(d, a[i]) == disc.Encode(d, ref[i]);
      }
      std::printf("%s, %s: goal bins equal to fp32's: %.3f\n", nn::WeightFormatName(w),
                  greedy ? "greedy" : "quick search", double(same) / double(a.size()));
      // measured 0.88 (bf16) and 0.98 (fp16) greedy; 0.27 and 0.47 for the quick search
      if (greedy)
        EXPECT_GE(double(same) / double(a.size()), w == nn::WeightFormat::kBf16 ? 0.8 : 0.95);
    }
  }
}

TEST(TtPlannerTest, SaveLoadResumesBitwise) {
  const TtConfig c = SmallConfig();
  auto net = RandomNet(c, 7);
  TtPlannerOptions o;
  o.search.beam_width = 3;
  o.search.expansion = 2;
  o.search.horizon = 2;
  o.search.top_k_state = 3;
  o.seed = 5;
  const int N = 2;
  TtPlanner a(net, SmallDisc(), {1.f, 1.f, 1.f}, o), b(net, SmallDisc(), {1.f, 1.f, 1.f}, o);
  a.Allocate(N);
  b.Allocate(N);
  RunPlans(&a, 4, 1, N);
  BinaryWriter w;
  a.SaveState(w);
  BinaryReader r(w.bytes(), "state");
  b.LoadState(r);
  EXPECT_EQ(RunPlans(&a, 5, 2, N), RunPlans(&b, 5, 2, N));
  // a planner of another shape refuses the state
  TtPlannerOptions other = o;
  other.search.beam_width = 4;
  TtPlanner d(net, SmallDisc(), {1.f, 1.f, 1.f}, other);
  d.Allocate(N);
  BinaryReader r2(w.bytes(), "state");
  EXPECT_THROW(d.LoadState(r2), Error);
}

// replan_every 3: steps 2 and 3 follow step 1's plan; step 4 searches again; resets search.
TEST(TtPlannerTest, ReplanEveryFollowsTheLastPlanInBetween) {
  const TtConfig c = SmallConfig();
  auto net = RandomNet(c, 9);
  const Discretizer disc = SmallDisc();
  TtPlannerOptions o;
  o.search.beam_width = 3;
  o.search.expansion = 2;
  o.search.horizon = 3;
  o.search.top_k_state = 3;
  o.search.replan_every = 3;
  o.seed = 2;
  const int N = 2, D = 3, M = 5;
  TtPlanner p(net, disc, {1.f, 1.f, 1.f}, o), every(net, disc, {1.f, 1.f, 1.f}, [&] {
    TtPlannerOptions e = o;
    e.search.replan_every = 1;
    return e;
  }());
  p.Allocate(N);
  every.Allocate(N);
  Rng rng(3);
  std::vector<float> obs(D * N), goal(D * N), goal1(D * N), reward(N, 1.f);
  std::vector<int32_t> plan0;
  for (int step = 0; step < 7; ++step) {
    for (float& x : obs) x = float(rng.Uniform(-1, 2));
    p.Plan(obs.data(), goal.data());
    every.Plan(obs.data(), goal1.data());
    const int age = step < 5 ? step % 3 : (step - 5) % 3;  // env 0 resets after step 4
    if (age == 0) plan0 = p.LastBestPlan(0);
    for (int d = 0; d < D; ++d)
      EXPECT_EQ(goal[d], disc.Centre(d, plan0[age * M + d])) << "step " << step << " dim " << d;
    // a searching step gives the same plan as searching every step (same draws, same context)
    if (step == 0)
      for (int i = 0; i < D * N; ++i) EXPECT_EQ(goal[i], goal1[i]);
    p.Observe(obs.data(), reward.data());
    every.Observe(obs.data(), reward.data());
    if (step == 4) {
      p.Reset(std::vector<uint8_t>{1, 0});
      every.Reset(std::vector<uint8_t>{1, 0});
    }
  }
  // save in the middle of a plan, resume bitwise
  TtPlanner q(net, disc, {1.f, 1.f, 1.f}, o);
  q.Allocate(N);
  BinaryWriter w;
  p.SaveState(w);
  BinaryReader r(w.bytes(), "state");
  q.LoadState(r);
  EXPECT_EQ(RunPlans(&p, 5, 4, N), RunPlans(&q, 5, 4, N));
}

TEST(TtPlannerTest, RejectsAPlanLongerThanTheWindow) {
  const TtConfig c = SmallConfig();  // 6 transitions
  auto net = RandomNet(c, 8);
  TtPlannerOptions o;
  o.search.horizon = 3;
  o.search.context_transitions = 3;  // 3 + 3 + 1 > 6
  EXPECT_THROW(TtPlanner(net, SmallDisc(), {1.f, 1.f, 1.f}, o), Error);
  o.search.context_transitions = 2;
  EXPECT_NO_THROW(TtPlanner(net, SmallDisc(), {1.f, 1.f, 1.f}, o));
}

}  // namespace
}  // namespace afb::planners

// --- no allocation per Plan ----------------------------------------------------------------------

#include "tests/alloc_counter.h"  // g_allocations (this binary's only copy)

namespace afb::planners {
namespace {

// Plan and Observe allocate nothing after Allocate, for every weight format.
TEST(TtPlannerTest, PlanDoesNotAllocate) {
  const auto [net, disc] = FullSizeModel();
  for (nn::WeightFormat w :
       {nn::WeightFormat::kFp32, nn::WeightFormat::kBf16, nn::WeightFormat::kFp16}) {
    TtPlannerOptions o;
    o.search.beam_width = 4;
    o.search.expansion = 2;
    o.search.horizon = 2;
    o.search.replan_every = 2;
    o.search.weights = w;
    TtPlanner p(net, disc, std::vector<float>(17, 1.f), o);
    p.Allocate(2);
    std::vector<float> obs(34, 0.5f), goal(34), reward(2, 1.f);
    p.Plan(obs.data(), goal.data());  // warm up
    p.Observe(obs.data(), reward.data());
    const int64_t before = g_allocations.load();
    for (int step = 0; step < 6; ++step) {
      obs[step] += 0.3f;
      p.Plan(obs.data(), goal.data());
      p.Observe(obs.data(), reward.data());
    }
    EXPECT_EQ(g_allocations.load() - before, 0) << nn::WeightFormatName(w);
  }
}

}  // namespace
}  // namespace afb::planners
