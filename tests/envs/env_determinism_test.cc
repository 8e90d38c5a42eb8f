// Determinism: seeds, thread counts and batch position never change the numbers.
#include <gtest/gtest.h>
#include <omp.h>

#include "envs/env.h"
#include "tests/envs/mujoco_fixture.h"

namespace afb::envs {
namespace {

// Steps a fresh env under fixed random actions; returns every batch.
std::vector<StepBatch> Rollout(const std::string& name, int n, uint64_t seed, int steps,
                               const EnvOptions& options = {}) {
  BatchedEnv env(name, n, options);
  StepBatch b = env.MakeBatch();
  std::vector<StepBatch> out;
  env.Reset(seed, &b);
  out.push_back(b);
  Rng rng(1234);
  for (int t = 0; t < steps; ++t) {
    env.Step(RandomActions(&rng, env.spec().act_dim, n), &b);
    out.push_back(b);
  }
  return out;
}

class EnvDeterminismTest : public MujocoTest, public ::testing::WithParamInterface<std::string> {
 protected:
  // Enough steps for two hopper episodes under random actions, and cheap elsewhere.
  int Steps() const {
    const EnvSpec s = MakeEnvSpec(GetParam());
    return s.family == "maze2d" ? 2 * s.max_episode_steps + 5 : 160;
  }
};

TEST_P(EnvDeterminismTest, SameSeedSameNumbersDifferentSeedDifferent) {
  const std::vector<StepBatch> a = Rollout(GetParam(), 3, 42, Steps(), Serial());
  const std::vector<StepBatch> b = Rollout(GetParam(), 3, 42, Steps(), Serial());
  const std::vector<StepBatch> c = Rollout(GetParam(), 3, 43, Steps(), Serial());
  int episodes = 0;
  for (size_t t = 0; t < a.size(); ++t) {
    ASSERT_TRUE(BatchesEqual(a[t], b[t])) << "step " << t;
    episodes += (a[t].terminated(0) || a[t].truncated(0));
  }
  if (GetParam() == "hopper" || GetParam().starts_with("maze2d")) {
    EXPECT_GE(episodes, 2);
  }
  EXPECT_FALSE(BatchesEqual(a[0], c[0]));
  EXPECT_FALSE(BatchesEqual(a.back(), c.back()));
}

TEST_P(EnvDeterminismTest, OneAndTwoThreadsAgreeBitwise) {
  EnvOptions one, two;
  one.num_threads = 1;
  two.num_threads = 2;
  const std::vector<StepBatch> a = Rollout(GetParam(), 8, 7, Steps() / 2, one);
  const std::vector<StepBatch> b = Rollout(GetParam(), 8, 7, Steps() / 2, two);
  for (size_t t = 0; t < a.size(); ++t) ASSERT_TRUE(BatchesEqual(a[t], b[t])) << "step " << t;
  // and through omp_set_num_threads with the default option
  const int saved = omp_get_max_threads();
  omp_set_num_threads(2);
  const std::vector<StepBatch> c = Rollout(GetParam(), 8, 7, Steps() / 2);
  omp_set_num_threads(saved);
  for (size_t t = 0; t < a.size(); ++t) ASSERT_TRUE(BatchesEqual(a[t], c[t])) << "step " << t;
}

TEST_P(EnvDeterminismTest, EnvIOfABatchEqualsASingleEnvSeededAsEnvI) {
  constexpr int kN = 4, kI = 2;
  const std::string name = GetParam();
  BatchedEnv batch(name, kN, Serial());
  EnvOptions single_options;
  single_options.first_stream = kI;
  BatchedEnv single(name, 1, Serial(single_options));
  StepBatch bb = batch.MakeBatch(), bs = single.MakeBatch();
  batch.Reset(9, &bb);
  single.Reset(9, &bs);
  Rng rng(5);
  const int act_dim = batch.spec().act_dim;
  for (int t = 0; t <= Steps(); ++t) {
    ASSERT_EQ(std::memcmp(bb.obs.col(kI).data(), bs.obs.data(), sizeof(float) * bs.obs.size()), 0)
        << "step " << t;
    ASSERT_EQ(bb.reward(kI), bs.reward(0)) << "step " << t;
    ASSERT_EQ(bb.truncated(kI), bs.truncated(0)) << "step " << t;
    ASSERT_EQ(bb.terminated(kI), bs.terminated(0)) << "step " << t;
    const Eigen::MatrixXf a = RandomActions(&rng, act_dim, kN);
    batch.Step(a, &bb);
    single.Step(a.col(kI), &bs);
  }
  EXPECT_EQ(batch.GetState(kI), single.GetState(0));
}

INSTANTIATE_TEST_SUITE_P(AllEnvs, EnvDeterminismTest, ::testing::ValuesIn(EnvNames()),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& ch : n)
                             if (ch == '-') ch = '_';
                           return n;
                         });

}  // namespace
}  // namespace afb::envs
