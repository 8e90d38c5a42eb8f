// SAC: one update against PyTorch (plain and guided), reward-sum mode, determinism across
// thread counts, bitwise resume, checkpoint damage, replay buffer, acting.
#include "algos/sac/sac.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include "algos/sac/random_transitions.h"
#include "core/atomic_file.h"
#include "tests/algos/nn/golden.h"

namespace afb::sac {
namespace {

using nn::testing::GoldenFile;

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("afb_sac_" + name)).string();
}

void LoadFlat(const MatF& flat, nn::ParamStore<float>* ps) {
  ASSERT_EQ(flat.size(), ps->size());
  std::copy_n(flat.data(), ps->size(), ps->params());
}

// Updated weights: Adam's first step moves each weight by about lr * sign(g), so elements whose
// gradient is within rounding of zero may legitimately differ by up to 2 lr; allow a few.
void ExpectWeightsClose(const std::string& what, const nn::ParamStore<float>& ps, const MatF& want,
                        double lr) {
  ASSERT_EQ(want.size(), ps.size()) << what;
  int64_t loose = 0, bad = 0, first_bad = -1;
  for (int64_t i = 0; i < ps.size(); ++i) {
    const double d = std::abs(double(ps.params()[i]) - want.data()[i]);
    if (d <= 2e-6 + 1e-5 * std::abs(want.data()[i])) continue;
    if (d <= 2.05 * lr) {
      ++loose;
    } else {
      if (first_bad < 0) first_bad = i;
      ++bad;
    }
  }
  EXPECT_EQ(bad, 0) << what << ": " << bad << " weights differ by more than 2 lr; first at "
                    << first_bad << ": " << ps.params()[first_bad] << " vs "
                    << want.data()[first_bad];
  EXPECT_LE(loose, std::max<int64_t>(2, ps.size() / 500))
      << what << ": " << loose << " weights differ by more than float rounding";
}

// The golden files' agent (obs 17, act 6, 64-64, batch 64) with their initial weights.
SacConfig GoldenConfig(GuideMode guide) {
  SacConfig cfg;
  cfg.obs_dim = 17;
  cfg.act_dim = 6;
  cfg.hidden = {64, 64};
  cfg.batch_size = 64;
  cfg.buffer_size = 64;
  cfg.guide = guide;
  return cfg;
}

void LoadGoldenInit(const GoldenFile& g, GuideMode guide, SacAgent* agent) {
  LoadFlat(g["actor_init"], &agent->actor());
  LoadFlat(g["q1_init"], &agent->critic(0));
  LoadFlat(g["q2_init"], &agent->critic(1));
  LoadFlat(g["q1_init"], &agent->target(0));
  LoadFlat(g["q2_init"], &agent->target(1));
  if (guide == GuideMode::kCritic) LoadFlat(g["qg_init"], &agent->guide());
}

void CheckGolden(const char* file, GuideMode guide) {
  const GoldenFile g(file);
  const SacConfig cfg = GoldenConfig(guide);
  SacAgent agent(cfg);
  LoadGoldenInit(g, guide, &agent);
  SacBatch batch;
  batch.Allocate(17, 6, 64);
  batch.obs = g["obs"];
  batch.act = g["act"];
  batch.reward = g["reward"];
  batch.next_obs = g["next_obs"];
  batch.terminated = g["terminated"];
  batch.r_g = g["r_g"];
  ASSERT_GT(batch.terminated.sum(), 0.0f);  // both branches of the bootstrap are exercised
  const SacStats st = agent.UpdateWithNoise(batch, g["eps_pi"], g["eps_next"]);
  const MatF& want = g["stats"];  // actor, critic, entropy-coefficient loss, alpha, guide loss
  EXPECT_NEAR(st.actor_loss, want(0), 1e-5 * std::abs(want(0)) + 1e-6);
  EXPECT_NEAR(st.critic_loss, want(1), 1e-5 * std::abs(want(1)) + 1e-6);
  EXPECT_NEAR(st.alpha_loss, want(2), 1e-5 * std::abs(want(2)) + 1e-7);
  EXPECT_EQ(st.alpha, want(3));
  EXPECT_NEAR(st.guide_loss, want(4), 1e-5 * std::abs(want(4)) + 1e-7);
  EXPECT_NEAR(agent.log_alpha(), g["log_alpha_after"](0), 1e-8);  // float32 Adam step of 3e-4
  const double lr = cfg.lr;
  ExpectWeightsClose("actor", agent.actor(), g["actor_after"], lr);
  ExpectWeightsClose("critic 1", agent.critic(0), g["q1_after"], lr);
  ExpectWeightsClose("critic 2", agent.critic(1), g["q2_after"], lr);
  ExpectWeightsClose("target 1", agent.target(0), g["qt1_after"], lr);
  ExpectWeightsClose("target 2", agent.target(1), g["qt2_after"], lr);
  if (guide == GuideMode::kCritic)
    ExpectWeightsClose("guide critic", agent.guide(), g["qg_after"], lr);
}

TEST(SacGoldenTest, OneUpdateMatchesPytorch) { CheckGolden("sac.bin", GuideMode::kNone); }
TEST(SacGoldenTest, OneGuidedUpdateMatchesPytorch) { CheckGolden("gsac.bin", GuideMode::kCritic); }

// 25 successive updates, a fresh batch and noise each (sac25.bin / gsac25.bin): checks what one
// update cannot, i.e. Adam's bias correction and moments after the first step, the entropy
// coefficient's own Adam, and Polyak averages compounding. Float rounding compounds too: a weight
// whose first-step gradient is within rounding of zero may take a step of the other sign, and
// Adam keeps that difference, so weights are compared with a bound of a few lr (the step size),
// and the per-step losses with a relative bound that still catches any off-by-one in the step
// count (Adam's bias correction changes step k's update by tens of percent for small k).
void CheckGoldenSteps(const char* file, GuideMode guide, int steps) {
  const GoldenFile g(file);
  const SacConfig cfg = GoldenConfig(guide);
  SacAgent agent(cfg);
  LoadGoldenInit(g, guide, &agent);
  const MatF& want = g["stats"];  // 5 x steps: actor, critic, alpha loss, alpha, guide loss
  ASSERT_EQ(want.cols(), steps);
  SacBatch batch;
  batch.Allocate(17, 6, 64);
  for (int k = 0; k < steps; ++k) {
    const std::string s = "_" + std::to_string(k);
    batch.obs = g["obs" + s];
    batch.act = g["act" + s];
    batch.reward = g["reward" + s];
    batch.next_obs = g["next_obs" + s];
    batch.terminated = g["terminated" + s];
    batch.r_g = g["r_g" + s];
    const SacStats st = agent.UpdateWithNoise(batch, g["eps_pi" + s], g["eps_next" + s]);
    EXPECT_NEAR(st.actor_loss, want(0, k), 1e-4 * std::abs(want(0, k)) + 1e-5) << "step " << k;
    EXPECT_NEAR(st.critic_loss, want(1, k), 1e-4 * std::abs(want(1, k)) + 1e-5) << "step " << k;
    EXPECT_NEAR(st.alpha_loss, want(2, k), 1e-4 * std::abs(want(2, k)) + 1e-6) << "step " << k;
    EXPECT_NEAR(st.alpha, want(3, k), 1e-6 * want(3, k)) << "step " << k;
    EXPECT_NEAR(st.guide_loss, want(4, k), 1e-4 * std::abs(want(4, k)) + 1e-6) << "step " << k;
  }
  EXPECT_NEAR(agent.log_alpha(), g["log_alpha_after"](0), 1e-7);
  // Measured at commit time: at most 19 of 5,761 weights of one critic beyond rounding, the worst
  // by 0.22 lr; everything else within 1.2e-7.
  auto expect_close = [&](const std::string& what, const nn::ParamStore<float>& ps, const MatF& w) {
    ASSERT_EQ(w.size(), ps.size()) << what;
    int64_t loose = 0, bad = 0, first_bad = -1;
    for (int64_t i = 0; i < ps.size(); ++i) {
      const double d = std::abs(double(ps.params()[i]) - w.data()[i]);
      if (d <= 1e-5 + 1e-4 * std::abs(w.data()[i])) continue;
      if (d <= cfg.lr) {
        ++loose;
      } else {
        if (first_bad < 0) first_bad = i;
        ++bad;
      }
    }
    EXPECT_EQ(bad, 0) << what << ": " << bad << " weights differ by more than lr after " << steps
                      << " steps; first at " << first_bad << ": " << ps.params()[first_bad]
                      << " vs " << w.data()[first_bad];
    EXPECT_LE(loose, ps.size() / 100) << what << ": " << loose << " weights beyond rounding";
  };
  expect_close("actor", agent.actor(), g["actor_after"]);
  expect_close("critic 1", agent.critic(0), g["q1_after"]);
  expect_close("critic 2", agent.critic(1), g["q2_after"]);
  expect_close("target 1", agent.target(0), g["qt1_after"]);
  expect_close("target 2", agent.target(1), g["qt2_after"]);
  if (guide == GuideMode::kCritic) expect_close("guide critic", agent.guide(), g["qg_after"]);
}

TEST(SacGoldenTest, TwentyFiveUpdatesMatchPytorch) {
  CheckGoldenSteps("sac25.bin", GuideMode::kNone, 25);
}
TEST(SacGoldenTest, TwentyFiveGuidedUpdatesMatchPytorch) {
  CheckGoldenSteps("gsac25.bin", GuideMode::kCritic, 25);
}

SacConfig SmallConfig(GuideMode guide = GuideMode::kNone) {
  SacConfig cfg;
  cfg.obs_dim = 5;
  cfg.act_dim = 2;
  cfg.hidden = {32, 32};
  cfg.batch_size = 16;
  cfg.buffer_size = 1000;
  cfg.guide = guide;
  cfg.seed = 7;
  return cfg;
}

// Random transitions, deterministic in seed.
void Fill(ReplayBuffer* buf, int n, uint64_t seed) { AddRandomTransitions(buf, n, seed, 0.05); }

// Reward-sum mode is plain SAC on r_e + beta r_g.
TEST(SacTest, RewardSumModeAddsGuideRewardToEnvReward) {
  SacAgent sum(SmallConfig(GuideMode::kRewardSum)), plain(SmallConfig());
  Fill(&sum.buffer(), 100, 1);
  SacBatch b;
  b.Allocate(5, 2, 16);
  Rng rng(3);
  sum.buffer().Sample(rng, &b);
  SacBatch b2 = b;
  b2.reward = b.reward + 3.0f * b.r_g;
  b2.r_g.setZero();
  const SacStats s1 = sum.Update(b), s2 = plain.Update(b2);
  // Equal up to rounding: the compiler may fuse r + beta * r_g into one FMA in one place only.
  EXPECT_NEAR(s1.critic_loss, s2.critic_loss, 1e-6 * std::abs(s2.critic_loss));
  EXPECT_NEAR(s1.actor_loss, s2.actor_loss, 1e-6 * std::abs(s2.actor_loss) + 1e-7);
  for (int j = 0; j < 2; ++j)
    for (int64_t i = 0; i < sum.critic(j).size(); ++i)
      ASSERT_NEAR(sum.critic(j).params()[i], plain.critic(j).params()[i], 1e-6)
          << "critic " << j << " index " << i;
}

uint64_t HashAfterUpdates(int threads, GuideMode guide, int updates) {
  SacConfig cfg;
  cfg.obs_dim = 17;
  cfg.act_dim = 6;
  cfg.hidden = {64, 64};  // the default width costs 16x more and tests nothing more
  cfg.buffer_size = 5000;
  cfg.guide = guide;
  cfg.num_threads = threads;
  cfg.seed = 42;
  SacAgent agent(cfg);
  Fill(&agent.buffer(), 5000, 9);
  for (int i = 0; i < updates; ++i) agent.TrainStep();
  return agent.StateHash();
}

TEST(SacTest, DeterministicAcrossThreadCounts) {
  const uint64_t one = HashAfterUpdates(1, GuideMode::kNone, 500);
  const uint64_t two = HashAfterUpdates(2, GuideMode::kNone, 500);
  EXPECT_EQ(one, two);
  EXPECT_EQ(HashAfterUpdates(1, GuideMode::kCritic, 100),
            HashAfterUpdates(2, GuideMode::kCritic, 100));
}

TEST(SacTest, ResumeIsBitwiseIdentical) {
  for (GuideMode guide : {GuideMode::kNone, GuideMode::kCritic}) {
    const std::string path = TempPath("resume.afb");
    SacAgent a(SmallConfig(guide));
    Fill(&a.buffer(), 300, 2);
    for (int i = 0; i < 20; ++i) a.TrainStep();
    a.Save(path);
    for (int i = 0; i < 20; ++i) a.TrainStep();
    Fill(&a.buffer(), 10, 3);
    a.TrainStep();

    SacConfig other = SmallConfig(guide);
    other.seed = 999;  // different init: everything must come from the file
    SacAgent b(other);
    b.Load(path);
    EXPECT_EQ(b.buffer().size(), 300);
    EXPECT_EQ(b.num_updates(), 20);
    for (int i = 0; i < 20; ++i) b.TrainStep();
    Fill(&b.buffer(), 10, 3);
    b.TrainStep();
    EXPECT_EQ(a.StateHash(), b.StateHash()) << GuideModeName(guide);
    std::filesystem::remove(path);
  }
}

TEST(SacTest, DamagedOrMismatchedCheckpointRejected) {
  const std::string path = TempPath("damaged.afb");
  SacAgent a(SmallConfig());
  Fill(&a.buffer(), 50, 4);
  a.TrainStep();
  a.Save(path);
  const std::string good = ReadFile(path);
  WriteFileAtomic(path, good.substr(0, good.size() / 2));
  EXPECT_THROW(a.Load(path), Error);
  std::string bad = good;
  bad[good.size() - 20] ^= 1;
  WriteFileAtomic(path, bad);
  try {
    a.Load(path);
    ADD_FAILURE() << "corrupted checkpoint accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
  WriteFileAtomic(path, good);
  SacConfig wider = SmallConfig();
  wider.hidden = {32, 48};
  SacAgent b(wider);
  try {
    b.Load(path);
    ADD_FAILURE() << "checkpoint of another architecture accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("hidden=32-32"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

TEST(SacTest, PolicyFileRoundTrip) {
  const std::string path = TempPath("policy.afb");
  SacAgent a(SmallConfig());
  a.SavePolicy(path);
  SacConfig other = SmallConfig();
  other.seed = 5;
  SacAgent b(other);
  b.LoadPolicy(path);
  MatF obs = MatF::Random(5, 3), x(2, 3), y(2, 3);
  Rng rng(1);
  a.Act(obs, true, rng, x);
  b.Act(obs, true, rng, y);
  EXPECT_EQ(x, y);
  std::filesystem::remove(path);
}

TEST(SacTest, ActShapesAndRange) {
  SacAgent a(SmallConfig());
  MatF obs = 10 * MatF::Random(5, 7), act(2, 7), act2(2, 7);
  Rng r1(1), r2(1);
  a.Act(obs, false, r1, act);
  a.Act(obs, false, r2, act2);
  EXPECT_EQ(act, act2);  // same rng state, same sample
  EXPECT_LE(act.cwiseAbs().maxCoeff(), 1.0f);
  a.Act(obs, true, r1, act);
  EXPECT_LE(act.cwiseAbs().maxCoeff(), 1.0f);
  MatF small(2, 3);
  EXPECT_THROW(a.Act(obs, true, r1, small), Error);
}

TEST(ReplayBufferTest, StoresRingAndSamples) {
  ReplayBuffer buf(2, 1, 4);
  MatF obs(2, 6), act(1, 6), next(2, 6);
  std::vector<float> rew(6), rg(6);
  std::vector<uint8_t> term(6, 0);
  for (int i = 0; i < 6; ++i) {
    obs.col(i) << float(i), float(10 + i);
    next.col(i) << float(100 + i), float(110 + i);
    act(0, i) = 0.1f * float(i);
    rew[i] = float(i);
    rg[i] = -float(i);
  }
  term[5] = 1;
  buf.Add(obs, act, rew.data(), next, term.data(), rg.data());
  EXPECT_EQ(buf.size(), 4);  // 6 added, capacity 4: transitions 2..5 remain
  SacBatch b;
  b.Allocate(2, 1, 64);
  Rng rng(1);
  buf.Sample(rng, &b);
  std::set<int> seen;
  for (int n = 0; n < 64; ++n) {
    const int i = int(b.reward(0, n));
    EXPECT_GE(i, 2);
    seen.insert(i);
    EXPECT_EQ(b.obs(0, n), float(i));
    EXPECT_EQ(b.next_obs(1, n), float(110 + i));
    EXPECT_EQ(b.act(0, n), 0.1f * float(i));
    EXPECT_EQ(b.r_g(0, n), -float(i));
    EXPECT_EQ(b.terminated(0, n), i == 5 ? 1.0f : 0.0f);
  }
  EXPECT_EQ(seen.size(), 4u);
  // same seed, same batch
  SacBatch c;
  c.Allocate(2, 1, 64);
  Rng rng2(1);
  buf.Sample(rng2, &c);
  EXPECT_EQ(b.reward, c.reward);
}

// Deferred guide rewards: a batch that draws a pending transition makes the buffer call
// fill_one until it is filled, and then reads exactly what a buffer given every r_g at Add reads.
TEST(ReplayBufferTest, DeferredGuideRewardsAreFilledBeforeTheyAreRead) {
  const int n = 6;
  MatF obs(2, 1), act(1, 1), next(2, 1);
  ReplayBuffer now(2, 1, 8), later(2, 1, 8);
  std::vector<float> rg(n);
  int filled = 0, calls = 0;
  later.DeferGuideRewards([&] {
    ++calls;
    later.FillGuideRewards(&rg[filled], 1);
    ++filled;
  });
  for (int i = 0; i < n; ++i) {
    obs << float(i), 0.0f;
    next << 0.0f, float(i);
    act(0, 0) = 0.5f;
    const float rew = float(i);
    const uint8_t term = 0;
    rg[i] = -1.5f * float(i);
    now.Add(obs, act, &rew, next, &term, &rg[i]);
    later.Add(obs, act, &rew, next, &term, nullptr);
  }
  EXPECT_THROW(later.Add(obs, act, rg.data(), next, nullptr, rg.data()), Error);
  later.FillGuideRewards(rg.data(), 2);  // transitions 0 and 1 known
  filled = 2;
  EXPECT_EQ(later.pending_guide_rewards(), 4);
  BinaryWriter w;
  EXPECT_THROW(later.Save(&w), Error) << "saved with pending guide rewards";
  SacBatch a, b;
  a.Allocate(2, 1, 32);
  b.Allocate(2, 1, 32);
  Rng r1(3), r2(3);
  now.Sample(r1, &a);
  later.Sample(r2, &b);
  EXPECT_EQ(a.r_g, b.r_g);
  EXPECT_EQ(a.obs, b.obs);
  // the batch drew the newest transition, so every pending one was filled, one call each
  EXPECT_EQ(a.reward.maxCoeff(), float(n - 1));
  EXPECT_EQ(calls, 4);
  EXPECT_EQ(later.pending_guide_rewards(), 0);
  EXPECT_THROW(later.FillGuideRewards(rg.data(), 1), Error) << "more rewards than pending";
}

}  // namespace
}  // namespace afb::sac

namespace afb::sac {
namespace {

// A one-step task (every transition terminal): reward = -|a - a*(s)|^2 with a*(s) =
// tanh(M s) / 2. From uniformly random actions SAC must learn a*(s): the deterministic
// action error has to fall well below that of the initial policy.
TEST(SacTest, LearnsAOneStepTask) {
  const int O = 3, A = 2, N = 4000;
  SacConfig cfg;
  cfg.obs_dim = O;
  cfg.act_dim = A;
  cfg.hidden = {64, 64};
  cfg.batch_size = 128;
  cfg.buffer_size = N;
  cfg.lr = 1e-3;
  cfg.seed = 3;
  SacAgent agent(cfg);
  Rng rng(11);
  MatF m(A, O);
  m << 1.0f, -0.5f, 0.3f, 0.2f, 0.8f, -0.7f;
  auto best = [&](const MatF& s) -> MatF { return 0.5f * (m * s).array().tanh().matrix(); };
  MatF obs(O, N), act(A, N);
  for (Eigen::Index i = 0; i < obs.size(); ++i) obs.data()[i] = float(rng.Normal());
  for (Eigen::Index i = 0; i < act.size(); ++i) act.data()[i] = float(rng.Uniform(-1, 1));
  const MatF target = best(obs);
  std::vector<float> rew(N), rg(N, 0.0f);
  std::vector<uint8_t> term(N, 1);
  for (int n = 0; n < N; ++n) rew[n] = -(act.col(n) - target.col(n)).squaredNorm();
  agent.buffer().Add(obs, act, rew.data(), obs, term.data(), rg.data());

  MatF test_obs(O, 256), test_act(A, 256);
  for (Eigen::Index i = 0; i < test_obs.size(); ++i) test_obs.data()[i] = float(rng.Normal());
  const MatF test_best = best(test_obs);
  auto error = [&] {
    agent.Act(test_obs, true, rng, test_act);
    return (test_act - test_best).squaredNorm() / 256.0;
  };
  const double before = error();
  for (int i = 0; i < 1500; ++i) agent.TrainStep();
  const double after = error();
  RecordProperty("error_before", std::to_string(before));
  RecordProperty("error_after", std::to_string(after));
  EXPECT_LT(after, 0.2 * before) << "error before " << before << ", after " << after;
  EXPECT_LT(after, 0.02);
}

}  // namespace
}  // namespace afb::sac
