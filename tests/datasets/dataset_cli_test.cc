// `afbench dataset info|validate|import` run as a user would: output, one-line errors naming
// the file, exit codes.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <limits>
#include <string>

#include "core/atomic_file.h"
#include "datasets/hdf5_file.h"
#include "datasets/offline_dataset.h"
#include "tests/datasets/test_util.h"
#include "tests/run_command.h"

namespace afb::data {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using testing_util::MakeToyDataset;

using Result = ::afb::testing_util::CommandResult;

// Runs afbench with the cache and D4RL's folder pointed into `dir`; with memory_limit_kb, under
// that address-space limit (ulimit -v), as a batch job's memory limit would.
Result RunAfbench(const std::string& dir, const std::string& args, int memory_limit_kb = 0) {
  const std::string limit =
      memory_limit_kb > 0 ? "ulimit -v " + std::to_string(memory_limit_kb) + " && " : "";
  return ::afb::testing_util::RunCommand(limit + "AFBENCH_DATA=" + dir +
                                         "/cache D4RL_DATASET_DIR=" + dir + "/d4rl " +
                                         std::string(AFB_BINARY) + " " + args);
}

// A hopper-shaped toy file (obs 11, act 3).
std::string HopperFile(const std::string& dir) {
  const std::string path = dir + "/hop.hdf5";
  WriteDataset(path, MakeToyDataset(400, 11, 3));
  return path;
}

int Lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

TEST(DatasetCliTest, InfoShowsKeysEpisodesAndScore) {
  const std::string dir = testing_util::TempDir("cli");
  const Result r = RunAfbench(dir, "dataset info " + HopperFile(dir) + " --task hopper-medium");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("400 transitions, obs dim 11, act dim 3"));
  EXPECT_THAT(r.out, HasSubstr("terminals              (400,)           bool"));
  EXPECT_THAT(r.out, HasSubstr("episodes  "));
  EXPECT_THAT(r.out, HasSubstr("score     "));
}

TEST(DatasetCliTest, BadFilesGiveOneLineNamingTheFile) {
  const std::string dir = testing_util::TempDir("cli");
  const std::string good = HopperFile(dir);
  // Missing, garbage, truncated, NaN.
  const std::string missing = dir + "/missing.hdf5";
  const std::string garbage = dir + "/garbage.hdf5";
  WriteFileAtomic(garbage, std::string(5000, '\x17'));
  const std::string truncated = dir + "/truncated.hdf5";
  std::filesystem::copy_file(good, truncated);
  std::filesystem::resize_file(truncated, std::filesystem::file_size(good) / 3);
  const std::string nan = dir + "/nan.hdf5";
  {
    Hdf5File f = Hdf5File::Create(nan);
    std::vector<float> obs(50 * 11, 0.0f), act(50 * 3, 0.0f), rew(50, 0.0f);
    obs[7] = std::numeric_limits<float>::quiet_NaN();
    std::vector<uint8_t> flags(50, 1);
    f.WriteFloats("observations", obs.data(), {50, 11});
    f.WriteFloats("actions", act.data(), {50, 3});
    f.WriteFloats("rewards", rew.data(), {50});
    f.WriteBools("terminals", flags.data(), 50);
    f.Close();
  }
  const std::pair<std::string, std::string> cases[] = {
      {missing, "no such file"},
      {garbage, "file signature not found"},
      {truncated, "truncated file"},
      {nan, "'observations' has 1 non-finite values"},
  };
  for (const auto& [file, what] : cases) {
    for (const char* cmd : {"info", "validate"}) {
      const Result r = RunAfbench(dir, std::string("dataset ") + cmd + " " + file);
      EXPECT_EQ(r.code, 1) << cmd << " " << file << "\n" << r.out;
      EXPECT_THAT(r.out, HasSubstr("afbench: error: " + file + ": ")) << cmd;
      EXPECT_THAT(r.out, HasSubstr(what)) << cmd;
      if (std::string(cmd) == "info") {
        EXPECT_EQ(Lines(r.out), 1) << r.out;
      }
    }
  }
}

// A 2.5 KB file (as h5py writes it) whose arrays declare 400M rows: `dataset info` and
// `validate` under a 1 GiB memory limit give one line naming the file and key, not
// "internal error: std::bad_alloc" after trying to allocate 46 GB.
TEST(DatasetCliTest, ShapesTheFileCannotHoldGiveOneLineNotBadAlloc) {
  if (!testing_util::HaveH5py()) GTEST_SKIP() << "/usr/bin/python3 has no h5py";
  const std::string dir = testing_util::TempDir("cli_declared");
  const std::string file = dir + "/huge.hdf5";
  std::string out;
  ASSERT_EQ(testing_util::RunH5pyCheck("declare " + file + " 400000000 29 8", &out), 0) << out;
  ASSERT_LT(std::filesystem::file_size(file), 10000u);
  for (const char* cmd : {"info", "validate"}) {
    const Result r = RunAfbench(dir, std::string("dataset ") + cmd + " " + file,
                                /*memory_limit_kb=*/1 << 20);
    EXPECT_EQ(r.code, 1) << cmd << "\n" << r.out;
    EXPECT_THAT(r.out, HasSubstr("afbench: error: " + file +
                                 ": 'observations' declares 400000000 x 29 float32 (46.4 GB) "
                                 "but the file holds 2.5 KB"))
        << cmd;
    EXPECT_THAT(r.out, Not(HasSubstr("bad_alloc"))) << cmd;
    if (std::string(cmd) == "info") {
      EXPECT_EQ(Lines(r.out), 1) << r.out;
    }
  }
}

TEST(DatasetCliTest, ValidateChecksTheTaskDims) {
  const std::string dir = testing_util::TempDir("cli");
  const std::string file = HopperFile(dir);
  const Result ok = RunAfbench(dir, "dataset validate " + file + " --task hopper-medium");
  EXPECT_EQ(ok.code, 0) << ok.out;
  EXPECT_THAT(ok.out, HasSubstr("ok: " + file));
  const Result bad = RunAfbench(dir, "dataset validate " + file + " --task halfcheetah-medium");
  EXPECT_EQ(bad.code, 1) << bad.out;
  EXPECT_THAT(bad.out, HasSubstr("afbench: error: " + file +
                                 ": wrong obs dim: file has 11, the task's env has 17"));
  EXPECT_THAT(bad.out, HasSubstr("afbench: error: " + file +
                                 ": wrong act dim: file has 3, the task's env has 6"));
}

TEST(DatasetCliTest, ImportRegistersTheFileUnderD4rlName) {
  const std::string dir = testing_util::TempDir("cli");
  const std::string file = HopperFile(dir);
  const Result r = RunAfbench(dir, "dataset import " + file + " --task hopper-medium-v2");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string cached = dir + "/cache/hopper_medium-v2.hdf5";
  EXPECT_THAT(r.out, HasSubstr(cached));
  EXPECT_TRUE(std::filesystem::exists(cached + ".json"));
  // The cache copy knows its task (from the sidecar).
  const Result info = RunAfbench(dir, "dataset info " + cached);
  EXPECT_EQ(info.code, 0) << info.out;
  EXPECT_THAT(info.out, HasSubstr("task      hopper-medium"));
  // A file for another env is refused.
  const Result wrong = RunAfbench(dir, "dataset import " + file + " --task walker2d-medium");
  EXPECT_EQ(wrong.code, 1) << wrong.out;
  EXPECT_THAT(wrong.out, HasSubstr("cannot import: " + file + ": wrong obs dim"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/cache/walker2d_medium-v2.hdf5"));
}

// A second import over a cached file is refused without --force: replacing the data silently
// would change what later runs and planners of the task train on.
TEST(DatasetCliTest, ImportOverACachedFileNeedsForce) {
  const std::string dir = testing_util::TempDir("cli_force");
  const std::string file = HopperFile(dir);
  ASSERT_EQ(RunAfbench(dir, "dataset import " + file + " --task hopper-medium").code, 0);
  const std::string cached = dir + "/cache/hopper_medium-v2.hdf5";
  const std::string before = ReadFile(cached);
  const std::string other = dir + "/other.hdf5";
  std::filesystem::copy_file(file, other);
  const Result again = RunAfbench(dir, "dataset import " + other + " --task hopper-medium");
  EXPECT_EQ(again.code, 1) << again.out;
  EXPECT_THAT(again.out, HasSubstr("afbench: error: " + cached + " exists; pass --force"));
  EXPECT_EQ(ReadFile(cached), before);
  const Result forced =
      RunAfbench(dir, "dataset import " + other + " --task hopper-medium --force");
  EXPECT_EQ(forced.code, 0) << forced.out;
  // importing the cached file itself is not a replacement
  EXPECT_EQ(RunAfbench(dir, "dataset import " + cached + " --task hopper-medium").code, 0);
}

}  // namespace
}  // namespace afb::data
