// `afbench behavior train` and `afbench dataset make|report` for locomotion, run as a user
// would: a smoke training of a few hundred steps, resume, then datasets from its policies.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "core/atomic_file.h"
#include "datasets/offline_dataset.h"
#include "tests/datasets/test_util.h"
#include "tests/run_command.h"

namespace afb::data {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

::afb::testing_util::CommandResult Afbench(const std::string& dir, const std::string& args) {
  return ::afb::testing_util::RunCommand("AFBENCH_DATA=" + dir + "/cache D4RL_DATASET_DIR=" + dir +
                                         "/d4rl " + std::string(AFB_BINARY) + " " + args);
}

TEST(LocomotionCliTest, BehaviorTrainThenMakeValidateReport) {
  const std::string dir = testing_util::TempDir("cli");
  const std::string out = dir + "/behavior/hopper";
  const std::string train =
      "behavior train --env hopper --steps 300 --eval-every 100 "
      "--eval-episodes 2 --checkpoint-every 100 --medium-score 0 "
      "--progress never --out " +
      out;
  // Stop at medium, then the same command without the flag continues to the end.
  auto r = Afbench(dir, train + " --stop-at-medium");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("100 of 300 env steps (stopped at medium"));
  r = Afbench(dir, train);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("300 of 300 env steps (finished)"));
  EXPECT_THAT(ReadFile(out + "/run/events.log"), HasSubstr("resume step=100"));
  EXPECT_THAT(ReadFile(out + "/medium.json"), HasSubstr("\"command\": \"afbench behavior train"));

  // select: the 2 best snapshots by their training evaluation are re-run for 3 episodes; the
  // one with the higher mean is written, bytes equal to its snapshot, and the choice is
  // reproducible.
  const std::string sel = "behavior select --run " + out + " --top 2 --episodes 3 --out ";
  r = Afbench(dir, sel + dir + "/sel1/expert.policy");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("300 of the run's steps evaluated, training finished"));
  const nlohmann::json chosen = nlohmann::json::parse(ReadFile(dir + "/sel1/expert.json"));
  ASSERT_EQ(chosen["select_candidates"].size(), 2u);
  double best = -1e300;
  for (const auto& c : chosen["select_candidates"])
    best = std::max(best, c["mean_return"].get<double>());
  EXPECT_EQ(chosen["sampled_eval"]["mean_return"].get<double>(), best);
  EXPECT_EQ(chosen["sampled_eval"]["episodes"].get<int>(), 3);
  EXPECT_TRUE(chosen["training_finished"].get<bool>());
  EXPECT_EQ(chosen["label"], "expert");
  const int64_t step = chosen["env_steps"];
  EXPECT_EQ(ReadFile(dir + "/sel1/expert.policy"),
            ReadFile(fmt::format("{}/snapshots/step-{}.policy", out, step)));
  r = Afbench(dir, sel + dir + "/sel2/expert.policy");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(ReadFile(dir + "/sel2/expert.policy"), ReadFile(dir + "/sel1/expert.policy"));
  r = Afbench(dir, "behavior select --run " + dir + "/cache");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.out, HasSubstr("no snapshots/ folder"));

  // Datasets from those policies (small sizes), validated and read by h5py.
  const std::string common = " --behavior-dir " + dir + "/behavior --num-envs 4 --threads 2";
  r = Afbench(dir, "dataset make --task hopper-medium --size 3000" + common);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string medium = dir + "/cache/hopper_medium-v2.hdf5";
  ASSERT_TRUE(fs::exists(medium)) << r.out;
  r = Afbench(dir, "dataset validate " + medium);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("task: hopper-medium"));
  const std::string script =
      std::string(AFB_SOURCE_DIR) + "/tests/datagen/locomotion_h5py_check.py";
  EXPECT_EQ(
      std::system(("/usr/bin/python3 " + script + " " + medium + " 3000 11 3 6 6 policy").c_str()),
      0);
  r = Afbench(dir, "dataset make --task hopper-medium --size 3000" + common);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.out, HasSubstr("exists; pass --force"));

  r = Afbench(dir, "dataset make --task hopper-medium-expert --size 5000" + common);
  ASSERT_EQ(r.code, 0) << r.out;
  const OfflineDataset me = ReadDataset(dir + "/cache/hopper_medium_expert-v2.hdf5");
  EXPECT_EQ(me.size, 5000);
  r = Afbench(dir, "dataset make --task hopper-medium-replay" + common);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(ReadDataset(dir + "/cache/hopper_medium_replay-v2.hdf5").size, 100);

  r = Afbench(dir,
              "dataset report --tasks hopper-medium hopper-medium-replay hopper-medium-expert "
              "walker2d-medium --out " +
                  dir + "/datasets.md");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string md = ReadFile(dir + "/datasets.md");
  EXPECT_THAT(md, HasSubstr("| hopper-medium | 3,000 |"));
  EXPECT_THAT(md, HasSubstr("| walker2d-medium | not generated |"));
  EXPECT_THAT(md, HasSubstr("D4RL medium-expert"));
  // medium-expert gets a row per part, the expert part marked against 85
  EXPECT_THAT(md, HasSubstr("| ↳ medium part |"));
  EXPECT_THAT(md, ::testing::ContainsRegex("↳ expert part \\| [0-9,]+ \\|.*\\((≥|BELOW) 85\\)"));

  // A task without policies names what is missing.
  r = Afbench(dir, "dataset make --task walker2d-medium" + common);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.out, HasSubstr("walker2d/medium.policy"));
}

}  // namespace
}  // namespace afb::data
