// `dataset info` / `validate` as library calls, the cache lookup and `dataset import`.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "datasets/cache.h"
#include "datasets/hdf5_file.h"
#include "datasets/inspect.h"
#include "tests/datasets/test_util.h"

namespace afb::data {
namespace {

using ::testing::Contains;
using ::testing::HasSubstr;
using testing_util::MakeToyDataset;
using testing_util::TempDir;

TEST(SummaryTest, CountsEpisodesReturnsAndScores) {
  const std::string path = TempDir("sum") + "/toy.hdf5";
  OfflineDataset d = MakeToyDataset(26, 3, 2);  // trajectories [0..12] T, [13..19] t, [20..25] T
  d.metadata[kMetaTask] = std::string("hopper-medium");
  WriteDataset(path, d);
  const DatasetSummary s = SummarizeDatasetFile(path);
  EXPECT_EQ(s.size, 26);
  EXPECT_EQ(s.obs_dim, 3);
  EXPECT_EQ(s.act_dim, 2);
  EXPECT_EQ(s.num_trajectories, 3);
  EXPECT_EQ(s.num_terminated, 2);
  EXPECT_EQ(s.dropped_tail, 0);
  EXPECT_EQ(s.min_length, 6);
  EXPECT_EQ(s.max_length, 13);
  // Returns: sum(0..12)/2 = 39, sum(13..19)/2 = 56, sum(20..25)/2 = 67.5.
  EXPECT_DOUBLE_EQ(s.return_mean, (39 + 56 + 67.5) / 3);
  EXPECT_EQ(s.task, "hopper-medium");
  TaskSpec ref = FindTask("hopper-medium");
  ref.ref_min = 0.0;
  ref.ref_max = 100.0;
  const std::string text = FormatSummary(s, &ref);
  EXPECT_THAT(text, HasSubstr("26 transitions, obs dim 3, act dim 2"));
  EXPECT_THAT(text, HasSubstr("observations           (26, 3)          float32  chunked gzip "
                              "fletcher32"));
  EXPECT_THAT(text, HasSubstr("rewards                (26,)            float32"));
  EXPECT_THAT(text, HasSubstr("3 (2 end on a terminal, 1 on a timeout)"));
  EXPECT_THAT(text, HasSubstr("return    54.17 ± "));
  EXPECT_THAT(text, HasSubstr("score     54.2 ± "));
  EXPECT_THAT(text, HasSubstr("afbench/recipe = toy"));
}

TEST(ValidateTest, CleanFilePassesWithStatistics) {
  const std::string path = TempDir("ok") + "/toy.hdf5";
  WriteDataset(path, MakeToyDataset(500, 17, 6));
  const ValidationReport r = ValidateDatasetFile(path, {17, 6});
  EXPECT_TRUE(r.ok()) << r.problems[0];
  EXPECT_THAT(r.notes, Contains(HasSubstr("trajectories")));
}

TEST(ValidateTest, WrongDimsAreProblems) {
  const std::string path = TempDir("dims") + "/toy.hdf5";
  WriteDataset(path, MakeToyDataset(50, 17, 6));
  const ValidationReport r = ValidateDatasetFile(path, {11, 3});
  EXPECT_THAT(r.problems, Contains(path + ": wrong obs dim: file has 17, the task's env has 11"));
  EXPECT_THAT(r.problems, Contains(path + ": wrong act dim: file has 6, the task's env has 3"));
}

TEST(ValidateTest, ReportsEveryProblemOfABadFile) {
  const std::string path = TempDir("bad") + "/bad.hdf5";
  {
    Hdf5File f = Hdf5File::Create(path);
    std::vector<float> obs(40 * 3, 0.0f), rew(41, std::nanf(""));
    std::vector<uint8_t> flags(40, 0);
    f.WriteFloats("observations", obs.data(), {40, 3});
    f.WriteFloats("rewards", rew.data(), {41});
    f.WriteBools("terminals", flags.data(), 40);
    f.Close();
  }
  const ValidationReport r = ValidateDatasetFile(path, {3, 1});
  EXPECT_THAT(r.problems, Contains(path + ": missing key 'actions'"));
  EXPECT_THAT(r.problems,
              Contains(path + ": mismatched N: 'rewards' has 41 rows but 'observations' has 40"));
}

TEST(ValidateTest, ExtraCheckRunsOnCleanFiles) {
  const std::string path = TempDir("extra") + "/toy.hdf5";
  WriteDataset(path, MakeToyDataset(30, 2, 1));
  int64_t seen = 0;
  const ValidationReport r = ValidateDatasetFile(
      path, {}, [&](const std::string&, const OfflineDataset& d, ValidationReport* rep) {
        seen = d.size;
        rep->problems.push_back("replay mismatch");
      });
  EXPECT_EQ(seen, 30);
  EXPECT_FALSE(r.ok());
}

// Points the cache and D4RL's folder at temporary folders for one test.
class CacheTest : public ::testing::Test {
 protected:
  void SetUp() override {
    cache_ = TempDir("cache");
    d4rl_ = TempDir("d4rl");
    setenv("AFBENCH_DATA", cache_.c_str(), 1);
    setenv("D4RL_DATASET_DIR", d4rl_.c_str(), 1);
  }
  void TearDown() override {
    unsetenv("AFBENCH_DATA");
    unsetenv("D4RL_DATASET_DIR");
  }
  std::string cache_, d4rl_;
};

TEST_F(CacheTest, SearchOrderAndHint) {
  EXPECT_EQ(DatasetCacheDir(), cache_);
  EXPECT_EQ(DatasetSearchDirs(), (std::vector<std::string>{cache_, d4rl_}));
  try {
    FindDatasetFile("hopper-medium", "hopper_medium-v2.hdf5");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_THAT(msg, HasSubstr("no dataset for task 'hopper-medium'"));
    EXPECT_THAT(msg, HasSubstr("hopper_medium-v2.hdf5"));
    EXPECT_THAT(msg, HasSubstr(cache_));
    EXPECT_THAT(msg, HasSubstr(d4rl_));
    EXPECT_THAT(msg, HasSubstr("afbench dataset make --task hopper-medium"));
    EXPECT_THAT(msg, HasSubstr("afbench dataset import FILE --task hopper-medium"));
  }
  // D4RL's folder is found; the cache wins when both have a usable file.
  WriteDataset(d4rl_ + "/hopper_medium-v2.hdf5", MakeToyDataset(20, 11, 3));
  EXPECT_EQ(FindDatasetFile("hopper-medium", "hopper_medium-v2.hdf5"),
            d4rl_ + "/hopper_medium-v2.hdf5");
  WriteDataset(cache_ + "/hopper_medium-v2.hdf5", MakeToyDataset(20, 11, 3));
  EXPECT_EQ(FindDatasetFile("hopper-medium", "hopper_medium-v2.hdf5"),
            cache_ + "/hopper_medium-v2.hdf5");
}

TEST_F(CacheTest, UnusableFileIsNamed) {
  WriteFileAtomic(cache_ + "/hopper_medium-v2.hdf5", "garbage");
  try {
    FindDatasetFile("hopper-medium", "hopper_medium-v2.hdf5");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("unusable"));
    EXPECT_THAT(e.what(), HasSubstr(cache_ + "/hopper_medium-v2.hdf5: cannot open HDF5 file"));
    EXPECT_THAT(e.what(), HasSubstr("afbench dataset import FILE --task hopper-medium"));
  }
}

TEST_F(CacheTest, ImportCopiesAndWritesSidecar) {
  const std::string src = TempDir("src") + "/downloaded.hdf5";
  WriteDataset(src, MakeToyDataset(120, 11, 3));
  const ImportResult r =
      ImportDataset(src, "hopper-medium", "hopper_medium-v2.hdf5", {11, 3}, ImportMode::kCopy);
  EXPECT_EQ(r.path, cache_ + "/hopper_medium-v2.hdf5");
  EXPECT_EQ(r.size, 120);
  EXPECT_FALSE(std::filesystem::is_symlink(r.path));
  EXPECT_EQ(FindDatasetFile("hopper-medium", "hopper_medium-v2.hdf5"), r.path);
  const auto j = nlohmann::json::parse(ReadFile(r.sidecar_path));
  EXPECT_EQ(j["task"], "hopper-medium");
  EXPECT_EQ(j["mode"], "copy");
  EXPECT_EQ(j["content_hash"], HashToHex(ContentHash(ReadDataset(r.path))));
  EXPECT_EQ(j["afbench_version"], AFB_VERSION);
  EXPECT_EQ(j["recipe"], "d4rl-import");
  // The task is recorded for `info` even for files whose metadata does not name it.
  EXPECT_EQ(RecordedTask(r.path, {}), "hopper-medium");
}

TEST_F(CacheTest, ImportCanLink) {
  const std::string src = TempDir("src") + "/downloaded.hdf5";
  WriteDataset(src, MakeToyDataset(50, 11, 3));
  const ImportResult r =
      ImportDataset(src, "hopper-medium", "hopper_medium-v2.hdf5", {11, 3}, ImportMode::kSymlink);
  EXPECT_TRUE(std::filesystem::is_symlink(r.path));
  EXPECT_EQ(ReadDataset(r.path).size, 50);
}

TEST_F(CacheTest, ImportRejectsAFileForAnotherEnv) {
  const std::string src = TempDir("src") + "/cheetah.hdf5";
  WriteDataset(src, MakeToyDataset(50, 17, 6));
  try {
    ImportDataset(src, "hopper-medium", "hopper_medium-v2.hdf5", {11, 3}, ImportMode::kCopy);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("cannot import: " + src + ": wrong obs dim: file has 17"));
  }
  EXPECT_FALSE(std::filesystem::exists(cache_ + "/hopper_medium-v2.hdf5"));
}

}  // namespace
}  // namespace afb::data
