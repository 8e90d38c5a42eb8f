// The env replay check: a dataset recorded from the env replays exactly; a tampered
// observation is found with its row.
#include "datasets/replay_check.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "envs/env.h"
#include "tests/datasets/test_util.h"

namespace afb::data {
namespace {

using ::testing::HasSubstr;

// Steps one env with random actions and records obs, qpos, qvel as a dataset writer would.
OfflineDataset Record(const std::string& env_name, int steps) {
  envs::BatchedEnv env(env_name, 1);
  const envs::EnvSpec& spec = env.spec();
  envs::StepBatch batch = env.MakeBatch();
  env.Reset(3, &batch);
  OfflineDataset d;
  d.obs_dim = spec.obs_dim;
  d.act_dim = spec.act_dim;
  d.nq = spec.nq;
  d.nv = spec.nv;
  Rng rng(5);
  Eigen::MatrixXf action(spec.act_dim, 1);
  for (int t = 0; t < steps; ++t) {
    // The state the observation was made in: obs, qpos, qvel of the same moment.
    const mjData* data = env.data(0);
    for (int k = 0; k < spec.obs_dim; ++k) d.observations.push_back(batch.obs(k, 0));
    for (int k = 0; k < spec.nq; ++k) d.qpos.push_back(static_cast<float>(data->qpos[k]));
    for (int k = 0; k < spec.nv; ++k) d.qvel.push_back(static_cast<float>(data->qvel[k]));
    for (int a = 0; a < spec.act_dim; ++a) {
      action(a, 0) = static_cast<float>(rng.Uniform(-1, 1));
      d.actions.push_back(action(a, 0));
    }
    env.Step(action, &batch);
    d.rewards.push_back(batch.reward(0));
    d.terminals.push_back(batch.terminated(0));
    d.timeouts.push_back(batch.truncated(0));
  }
  d.size = steps;
  return d;
}

TEST(ReplayCheckTest, RecordedDataReplays) {
  for (const char* env : {"hopper", "maze2d-umaze"}) {
    const OfflineDataset d = Record(env, 300);
    const ReplayResult r = ReplayObservations(d, env, 50);
    EXPECT_EQ(r.rows_checked, 50) << env;
    // qpos/qvel are stored as float32, so the replayed observation may differ by rounding.
    EXPECT_LT(r.max_abs_error, 1e-4) << env;
  }
}

TEST(ReplayCheckTest, TamperedObservationIsAProblem) {
  OfflineDataset d = Record("hopper", 101);
  d.observations[100 * d.obs_dim + 4] += 0.5f;  // the last row is always checked
  d.metadata[kMetaRecipe] = std::string("test");
  d.metadata[kMetaSeed] = int64_t{1};
  const std::string path = testing_util::TempDir("replay") + "/hop.hdf5";
  WriteDataset(path, d);
  const ValidationReport report =
      ValidateDatasetFile(path, {d.obs_dim, d.act_dim, d.nq, d.nv}, MakeReplayCheck("hopper", 20));
  ASSERT_EQ(report.problems.size(), 1u);
  EXPECT_THAT(report.problems[0], HasSubstr(path + ": observations do not match infos/qpos"));
  EXPECT_THAT(report.problems[0], HasSubstr("at row 100, dim 4"));
}

TEST(ReplayCheckTest, FilesWithoutInfosGetANote) {
  const std::string path = testing_util::TempDir("noinfo") + "/toy.hdf5";
  WriteDataset(path, testing_util::MakeToyDataset(40, 11, 3));
  const ValidationReport report = ValidateDatasetFile(path, {11, 3}, MakeReplayCheck("hopper"));
  EXPECT_TRUE(report.ok());
  EXPECT_THAT(report.notes, ::testing::Contains(HasSubstr("env replay not checked")));
}

}  // namespace
}  // namespace afb::data
