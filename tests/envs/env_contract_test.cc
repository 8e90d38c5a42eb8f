// The BatchedEnv contract, checked for every registered env.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "envs/env.h"
#include "tests/envs/mujoco_fixture.h"

namespace afb::envs {
namespace {

class EnvContractTest : public MujocoTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(EnvContractTest, ShapesFinitenessAndRewardTerms) {
  constexpr int kN = 3;
  BatchedEnv env(GetParam(), kN, Serial());
  const EnvSpec& s = env.spec();
  StepBatch b = env.MakeBatch();
  env.Reset(7, &b);
  EXPECT_EQ(b.obs.rows(), s.obs_dim);
  EXPECT_EQ(b.obs.cols(), kN);
  EXPECT_EQ(b.reward_terms.rows(), static_cast<int>(s.reward_terms.size()));
  EXPECT_TRUE(b.obs.allFinite());
  EXPECT_TRUE((b.obs.array() == b.final_obs.array()).all());
  Rng rng(1);
  for (int t = 0; t < 60; ++t) {
    env.Step(RandomActions(&rng, s.act_dim, kN), &b);
    ASSERT_TRUE(b.obs.allFinite()) << "step " << t;
    ASSERT_TRUE(b.final_obs.allFinite()) << "step " << t;
    ASSERT_TRUE(b.reward.allFinite()) << "step " << t;
    for (int i = 0; i < kN; ++i) {
      // reward is the float sum of its terms, in order
      float sum = 0.0f;
      for (int k = 0; k < b.reward_terms.rows(); ++k) sum += b.reward_terms(k, i);
      ASSERT_EQ(sum, b.reward(i)) << "step " << t << " env " << i;
      ASSERT_GE(b.elapsed(i), 1);
      if (!b.terminated(i) && !b.truncated(i)) {
        ASSERT_TRUE((b.obs.col(i).array() == b.final_obs.col(i).array()).all());
        float obs[64];
        env.Observe(i, obs);
        ASSERT_EQ(std::memcmp(obs, b.obs.col(i).data(), sizeof(float) * s.obs_dim), 0);
      }
    }
  }
  ExpectNoDataWarnings(env, b);
}

TEST_P(EnvContractTest, ActionsAreClipped) {
  constexpr int kN = 2;
  BatchedEnv wild(GetParam(), kN, Serial()), clipped(GetParam(), kN, Serial());
  const int act_dim = wild.spec().act_dim;
  StepBatch bw = wild.MakeBatch(), bc = clipped.MakeBatch();
  wild.Reset(3, &bw);
  clipped.Reset(3, &bc);
  Rng rng(2);
  for (int t = 0; t < 20; ++t) {
    const Eigen::MatrixXf a = RandomActions(&rng, act_dim, kN, 5.0);
    wild.Step(a, &bw);
    Eigen::MatrixXf c = a;
    for (int k = 0; k < c.size(); ++k) c.data()[k] = std::clamp(c.data()[k], -1.0f, 1.0f);
    clipped.Step(c, &bc);
    ASSERT_TRUE(BatchesEqual(bw, bc)) << "step " << t;
    // ctrl stays inside the actuators' ctrlrange
    const mjModel* m = wild.model();
    for (int j = 0; j < m->nu; ++j) {
      ASSERT_GE(wild.data(0)->ctrl[j], m->actuator_ctrlrange[2 * j]);
      ASSERT_LE(wild.data(0)->ctrl[j], m->actuator_ctrlrange[2 * j + 1]);
    }
  }
}

TEST_P(EnvContractTest, BadShapesAndArgumentsThrow) {
  EXPECT_THROW(BatchedEnv(GetParam(), 0), Error);
  BatchedEnv env(GetParam(), 2, Serial());
  StepBatch b = env.MakeBatch();
  env.Reset(0, &b);
  const int act_dim = env.spec().act_dim;
  try {
    env.Step(Eigen::MatrixXf::Zero(act_dim + 1, 2), &b);
    FAIL() << "expected afb::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(act_dim + 1)), std::string::npos);
  }
  EXPECT_THROW(env.Step(Eigen::MatrixXf::Zero(act_dim, 3), &b), Error);
  EXPECT_THROW(env.GetState(2), Error);
}

TEST_P(EnvContractTest, TruncatesExactlyAtTheLimit) {
  BatchedEnv env(GetParam(), 1, Serial());
  const EnvSpec& s = env.spec();
  StepBatch b = env.MakeBatch();
  env.Reset(11, &b);
  // jump to two steps before the limit (zero actions keep every task alive for two steps)
  EnvState st = env.GetState(0);
  st.elapsed = s.max_episode_steps - 2;
  env.SetState(0, st);
  const Eigen::MatrixXf zero = Eigen::MatrixXf::Zero(s.act_dim, 1);
  env.Step(zero, &b);
  EXPECT_EQ(b.elapsed(0), s.max_episode_steps - 1);
  EXPECT_FALSE(b.truncated(0));
  EXPECT_FALSE(b.terminated(0));
  const Eigen::VectorXf before = b.obs.col(0);
  env.Step(zero, &b);
  EXPECT_EQ(b.elapsed(0), s.max_episode_steps);
  EXPECT_TRUE(b.truncated(0));
  EXPECT_FALSE(b.terminated(0));
  // final_obs is the last state of the episode, obs the reset state
  EXPECT_FALSE((b.final_obs.col(0).array() == b.obs.col(0).array()).all());
  EXPECT_FALSE((b.final_obs.col(0).array() == before.array()).all());
  float reset_obs[64];
  env.Observe(0, reset_obs);
  EXPECT_EQ(std::memcmp(reset_obs, b.obs.col(0).data(), sizeof(float) * s.obs_dim), 0);
  env.Step(zero, &b);
  EXPECT_EQ(b.elapsed(0), 1);
  ExpectNoDataWarnings(env, b);
}

TEST_P(EnvContractTest, GetStateSetStateContinuesBitwise) {
  constexpr int kN = 2;
  BatchedEnv a(GetParam(), kN, Serial()), c(GetParam(), kN, Serial());
  const int act_dim = a.spec().act_dim;
  StepBatch ba = a.MakeBatch(), bc = c.MakeBatch();
  a.Reset(5, &ba);
  c.Reset(99, &bc);  // different seed: everything must come from the state
  Rng rng(3);
  for (int t = 0; t < 25; ++t) a.Step(RandomActions(&rng, act_dim, kN), &ba);
  // snapshot through a checkpoint round trip
  for (int i = 0; i < kN; ++i) {
    BinaryWriter w;
    a.GetState(i).Serialize(w);
    BinaryReader r(w.bytes(), "state");
    EnvState st;
    st.Deserialize(r);
    EXPECT_EQ(st, a.GetState(i));
    c.SetState(i, st);
    float oa[64], oc[64];
    a.Observe(i, oa);
    c.Observe(i, oc);
    ASSERT_EQ(std::memcmp(oa, oc, sizeof(float) * a.spec().obs_dim), 0) << "env " << i;
  }
  // continue both with the same actions, through autoresets
  for (int t = 0; t < 120; ++t) {
    const Eigen::MatrixXf act = RandomActions(&rng, act_dim, kN);
    a.Step(act, &ba);
    c.Step(act, &bc);
    ASSERT_TRUE(BatchesEqual(ba, bc)) << "step " << t;
  }
  // a truncated payload is rejected
  BinaryWriter w;
  a.GetState(0).Serialize(w);
  const std::string cut = w.bytes().substr(0, w.bytes().size() - 3);
  BinaryReader r(cut, "cut state");
  EnvState st;
  EXPECT_THROW(st.Deserialize(r), Error);
}

INSTANTIATE_TEST_SUITE_P(AllEnvs, EnvContractTest, ::testing::ValuesIn(EnvNames()),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& ch : n)
                             if (ch == '-') ch = '_';
                           return n;
                         });

}  // namespace
}  // namespace afb::envs
