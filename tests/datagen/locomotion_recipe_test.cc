// Behavior policies, batched rollouts, medium-replay conversion and the medium-expert rule.
#include "datagen/locomotion_recipe.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "algos/sac/sac.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "datagen/behavior_train.h"
#include "datagen/policy_rollout.h"
#include "datasets/inspect.h"
#include "datasets/offline_dataset.h"
#include "datasets/replay_check.h"
#include "envs/env.h"
#include "tests/datasets/test_util.h"

namespace afb::data {
namespace {

namespace fs = std::filesystem;
using testing_util::MakeToyDataset;
using testing_util::TempDir;

// A freshly initialised (untrained, seeded) SAC actor for `env`, saved as a behavior policy.
std::string SaveInitPolicy(const std::string& env, const std::string& dir, uint64_t seed) {
  const envs::EnvSpec spec = envs::MakeEnvSpec(env);
  sac::SacConfig c;
  c.obs_dim = spec.obs_dim;
  c.act_dim = spec.act_dim;
  c.buffer_size = 1;
  c.seed = seed;
  sac::SacAgent agent(c);
  const std::string path = dir + "/" + env + ".policy";
  nlohmann::ordered_json info;
  info["env"] = env;
  info["label"] = "test";
  info["env_steps"] = 0;
  SaveBehaviorPolicy(agent, path, info);
  return path;
}

RolloutConfig Config(const std::string& env, int64_t size, int num_envs, int threads) {
  RolloutConfig rc;
  rc.env = env;
  rc.size = size;
  rc.seed = 11;
  rc.num_envs = num_envs;
  rc.threads = threads;
  rc.progress = ProgressBar::Mode::kNever;
  return rc;
}

int RunPython(const std::string& args) {
  const std::string script =
      std::string(AFB_SOURCE_DIR) + "/tests/datagen/locomotion_h5py_check.py";
  return std::system(("/usr/bin/python3 " + script + " " + args).c_str());
}

TEST(BehaviorPolicyTest, RoundTripActsLikeTheAgent) {
  const std::string dir = TempDir("p");
  const std::string path = SaveInitPolicy("hopper", dir, 3);
  BehaviorPolicy policy("hopper", path);
  EXPECT_EQ(policy.obs_dim(), 11);
  EXPECT_EQ(policy.act_dim(), 3);
  EXPECT_EQ(ReadPolicySidecar(path)["label"], "test");
  // Same weights as a fresh agent with the same seed: same deterministic and sampled actions.
  sac::SacConfig c;
  c.obs_dim = 11;
  c.act_dim = 3;
  c.buffer_size = 1;
  c.seed = 3;
  sac::SacAgent agent(c);
  nn::Mat<float> obs = nn::Mat<float>::Random(11, 5), a(3, 5), b(3, 5);
  Rng r1(9), r2(9);
  policy.Act(obs, true, r1, a);
  agent.Act(obs, true, r2, b);
  EXPECT_EQ(a, b);
  policy.Act(obs, false, r1, a);
  agent.Act(obs, false, r2, b);
  EXPECT_EQ(a, b);
  // D4RL's metadata/policy arrays: fc0 is (256 x obs) row-major = actor.0.weight.
  const Metadata m = policy.D4rlPolicyMetadata();
  const auto& fc0 = std::get<FloatArray>(m.at("policy/fc0/weight"));
  ASSERT_EQ(fc0.shape, (std::vector<int64_t>{256, 11}));
  const auto w = agent.actor().Param(agent.actor().Find("actor.0.weight").slice);
  EXPECT_EQ(fc0.values[1 * 11 + 4], w(1, 4));
  const auto& ls = std::get<FloatArray>(m.at("policy/last_fc_log_std/bias"));
  ASSERT_EQ(ls.shape, (std::vector<int64_t>{3}));
  const auto head_b = agent.actor().Param(agent.actor().Find("actor.2.bias").slice);
  EXPECT_EQ(ls.values[2], head_b(3 + 2, 0));
}

TEST(BehaviorPolicyTest, RejectsCorruptTruncatedAndMismatchedFiles) {
  const std::string dir = TempDir("c");
  const std::string path = SaveInitPolicy("hopper", dir, 1);
  EXPECT_THROW(BehaviorPolicy("halfcheetah", path), Error);  // other dims
  EXPECT_THROW(BehaviorPolicy("hopper", dir + "/missing.policy"), Error);
  std::string bytes = ReadFile(path);
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  WriteFileAtomic(dir + "/flipped.policy", flipped);
  try {
    BehaviorPolicy p("hopper", dir + "/flipped.policy");
    ADD_FAILURE() << "a flipped byte was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("flipped.policy"), std::string::npos) << e.what();
  }
  WriteFileAtomic(dir + "/short.policy", bytes.substr(0, bytes.size() - 100));
  EXPECT_THROW(BehaviorPolicy("hopper", dir + "/short.policy"), Error);
  EXPECT_THROW(ReadPolicySidecar(dir + "/short.policy"), Error);  // no sidecar
}

TEST(RolloutTest, SameSeedSameDataAtOneAndTwoThreads) {
  const std::string dir = TempDir("d");
  BehaviorPolicy policy("hopper", SaveInitPolicy("hopper", dir, 2));
  const OfflineDataset a = RolloutPolicy(policy, Config("hopper", 3000, 8, 1));
  const OfflineDataset b = RolloutPolicy(policy, Config("hopper", 3000, 8, 2));
  EXPECT_EQ(ContentHash(a), ContentHash(b));
  EXPECT_EQ(a.observations, b.observations);
  RolloutConfig other = Config("hopper", 3000, 8, 1);
  other.seed = 12;
  EXPECT_NE(ContentHash(a), ContentHash(RolloutPolicy(policy, other)));
  // Sampled actions differ from the deterministic policy's.
  RolloutConfig det = Config("hopper", 3000, 8, 1);
  det.deterministic = true;
  EXPECT_NE(a.actions, RolloutPolicy(policy, det).actions);
}

TEST(RolloutTest, EpisodesAreWholeAndConsistent) {
  const std::string dir = TempDir("l");
  BehaviorPolicy policy("hopper", SaveInitPolicy("hopper", dir, 4));
  const int64_t n = 4000;
  const OfflineDataset d = RolloutPolicy(policy, Config("hopper", n, 6, 1));
  ASSERT_EQ(d.size, n);
  ASSERT_EQ(d.nq, 6);
  ASSERT_EQ(d.nv, 6);
  // An untrained hopper falls: terminal episodes; inside an episode next_obs[i] == obs[i + 1];
  // observation = qpos[1:] + clip(qvel); the last (cut) episode has no flag.
  int64_t ends = 0, start = 0;
  for (int64_t i = 0; i < n; ++i) {
    ASSERT_FALSE(d.terminals[i] && d.timeouts[i]) << i;
    for (int k = 0; k < 5; ++k) ASSERT_EQ(d.observations[i * 11 + k], d.qpos[i * 6 + 1 + k]) << i;
    if (d.terminals[i] || d.timeouts[i]) {
      ++ends;
      start = i + 1;
    } else if (i + 1 < n) {
      for (int k = 0; k < 11; ++k)
        ASSERT_EQ(d.next_observations[i * 11 + k], d.observations[(i + 1) * 11 + k]) << i;
    }
  }
  EXPECT_GT(ends, 20);
  EXPECT_EQ(std::get<int64_t>(d.metadata.at("afbench/num_episodes_complete")), ends);
  EXPECT_FALSE(d.terminals[n - 1] || d.timeouts[n - 1]);
  EXPECT_LT(start, n);

  // halfcheetah never terminates: every whole episode is 1000 steps and ends on a timeout.
  BehaviorPolicy cheetah("halfcheetah", SaveInitPolicy("halfcheetah", dir, 5));
  const OfflineDataset c = RolloutPolicy(cheetah, Config("halfcheetah", 2500, 2, 1));
  int64_t last = -1;
  for (int64_t i = 0; i < c.size; ++i) {
    EXPECT_FALSE(c.terminals[i]);
    if (c.timeouts[i]) {
      EXPECT_EQ(i - last, 1000) << i;
      last = i;
    }
  }
  EXPECT_EQ(last, 1999);  // two whole episodes, then 500 steps of a cut one
}

TEST(RolloutTest, FileHasD4rlLayoutAndValidates) {
  const std::string dir = TempDir("f");
  BehaviorPolicy policy("walker2d", SaveInitPolicy("walker2d", dir, 6));
  OfflineDataset d = RolloutPolicy(policy, Config("walker2d", 1500, 4, 2));
  d.metadata[kMetaRecipe] = std::string("test rollout");
  d.metadata[kMetaSeed] = int64_t{11};
  const std::string file = dir + "/walker.hdf5";
  WriteDataset(file, d);
  const OfflineDataset back = ReadDataset(file);
  EXPECT_EQ(ContentHash(back), ContentHash(d));
  DatasetExpectations e;
  e.obs_dim = 17;
  e.act_dim = 6;
  e.nq = 9;
  e.nv = 9;
  const ValidationReport report = ValidateDatasetFile(file, e, MakeReplayCheck("walker2d", 200));
  EXPECT_TRUE(report.ok()) << (report.problems.empty() ? "" : report.problems[0]);
  EXPECT_EQ(RunPython(file + " 1500 17 6 9 9 policy"), 0);
}

TEST(MediumExpertTest, MediumCutAtLastEpisodeEndThenExpertCapped) {
  OfflineDataset medium = MakeToyDataset(50, 3, 2);  // ends at 12, 19, 25, 38, 39; tail 40..49
  OfflineDataset expert = MakeToyDataset(30, 3, 2);
  for (float& r : expert.rewards) r += 1000.0f;
  medium.qpos.assign(50 * 2, 1.0f);
  medium.qvel.assign(50 * 2, 2.0f);
  expert.qpos.assign(30 * 2, 3.0f);
  expert.qvel.assign(30 * 2, 4.0f);
  medium.nq = medium.nv = expert.nq = expert.nv = 2;
  expert.metadata["algorithm"] = std::string("SAC");
  const OfflineDataset d = ConcatMediumExpert(medium, expert, 1000);
  ASSERT_EQ(d.size, 40 + 30);
  EXPECT_EQ(d.rewards[39], medium.rewards[39]);
  EXPECT_EQ(d.rewards[40], expert.rewards[0]);
  EXPECT_TRUE(d.timeouts[39]);
  EXPECT_EQ(d.observations[40 * 3 + 1], expert.observations[1]);
  EXPECT_EQ(d.qpos[40 * 2], 3.0f);
  EXPECT_EQ(std::get<std::string>(d.metadata.at("algorithm")), "SAC");
  EXPECT_EQ(std::get<int64_t>(d.metadata.at("afbench/medium_transitions")), 40);
  // The cap cuts the expert part.
  const OfflineDataset capped = ConcatMediumExpert(medium, expert, 55);
  ASSERT_EQ(capped.size, 55);
  EXPECT_EQ(capped.rewards[54], expert.rewards[14]);
  EXPECT_EQ(std::get<int64_t>(capped.metadata.at("afbench/expert_transitions")), 15);
  // Different dims are an error.
  EXPECT_THROW(ConcatMediumExpert(medium, MakeToyDataset(5, 4, 2), 100), Error);
}

TEST(BehaviorTrainTest, MediumReplayAndItsDeterministicRegeneration) {
  const std::string dir = TempDir("t");
  BehaviorTrainConfig c;
  c.env = "hopper";
  c.total_steps = 400;
  c.eval_every = 200;
  c.eval_episodes = 2;
  c.checkpoint_every = 200;
  c.medium_score = 0;  // the first evaluation is "medium"
  c.out = dir + "/run";
  c.command = "test";
  c.progress = ProgressBar::Mode::kNever;
  const BehaviorTrainResult r = TrainBehavior(c);
  EXPECT_TRUE(r.finished);
  EXPECT_EQ(r.medium_step, 200);
  for (const char* f : {"medium.policy", "medium.json", "expert.policy", "expert.json",
                        "final.policy", "final.json", "status.json", "snapshots/step-400.policy"})
    EXPECT_TRUE(fs::exists(c.out + "/" + f)) << f;
  const nlohmann::json m = ReadPolicySidecar(c.out + "/medium.policy");
  EXPECT_EQ(m["label"], "medium");
  EXPECT_EQ(m["env_steps"], 200);
  EXPECT_EQ(m["training"]["train_every"], 1);
  EXPECT_TRUE(m["sampled_eval"].contains("normalized_score"));
  EXPECT_EQ(ReadPolicySidecar(c.out + "/expert.policy")["training_finished"], true);

  // medium-replay: the first 200 transitions, flags from the replay, whole hopper episodes.
  const OfflineDataset replay = ReadDataset(MediumReplayPath(c.out, "hopper"));
  ASSERT_EQ(replay.size, 200);
  ASSERT_EQ(replay.nq, 6);
  int64_t ends = 0;
  for (int64_t i = 0; i < replay.size; ++i) ends += replay.terminals[i] || replay.timeouts[i];
  EXPECT_GT(ends, 0);
  for (int64_t i = 0; i + 1 < replay.size; ++i)
    if (!replay.terminals[i] && !replay.timeouts[i])
      ASSERT_EQ(replay.next_observations[i * 11], replay.observations[(i + 1) * 11]) << i;

  // Rerunning the training to the medium step reproduces policy and buffer bit for bit.
  BehaviorTrainConfig again = c;
  again.out = dir + "/again";
  again.total_steps = again.replay_at = 200;
  again.buffer_size = 400;
  TrainBehavior(again);
  EXPECT_EQ(ReadFile(again.out + "/snapshots/step-200.policy"), ReadFile(c.out + "/medium.policy"));
  EXPECT_EQ(ContentHash(ReadDataset(MediumReplayPath(again.out, "hopper"))), ContentHash(replay));

  // The recipe regenerates it the same way when no file is beside the policies.
  fs::create_directories(dir + "/behavior/hopper");
  for (const char* f : {"medium.policy", "medium.json"})
    fs::copy_file(c.out + "/" + f, dir + "/behavior/hopper/" + f,
                  fs::copy_options::overwrite_existing);
  LocomotionRecipe recipe;
  recipe.task = FindTask("hopper-medium-replay");
  recipe.behavior_dir = dir + "/behavior";
  recipe.work_dir = dir + "/work";
  recipe.progress = ProgressBar::Mode::kNever;
  EXPECT_EQ(ContentHash(MakeLocomotionDataset(recipe)), ContentHash(replay));
}

TEST(BehaviorTrainTest, ReplayOfAnotherSeedsBufferIsRejected) {
  sac::ReplayBuffer buffer(11, 3, 10);
  envs::BatchedEnv env("hopper", 1);
  envs::StepBatch batch = env.MakeBatch();
  env.Reset(SeedFor(uint64_t{5}, "train"), &batch);
  nn::Mat<float> obs = batch.obs, act = nn::Mat<float>::Zero(3, 1);
  for (int t = 0; t < 5; ++t) {
    obs = batch.obs;
    env.Step(act, &batch);
    const float zero = 0;
    buffer.Add(obs, act, batch.reward.data(), batch.final_obs, batch.terminated.data(), &zero);
  }
  EXPECT_EQ(ReplayBufferToDataset(buffer, {"hopper", 1, 5, 1}).size, 5);
  try {
    ReplayBufferToDataset(buffer, {"hopper", 1, 6, 1});
    ADD_FAILURE() << "another seed's buffer was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("row 0"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace afb::data
