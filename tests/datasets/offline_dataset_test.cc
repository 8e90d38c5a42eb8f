// Round trips of D4RL-layout files: C++ -> C++, C++ -> h5py, h5py -> C++ (float32 and
// float64, (N, 1) flags, missing timeouts); and every kind of bad file giving one clear line.
#include "datasets/offline_dataset.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include "core/error.h"
#include "datasets/hdf5_file.h"
#include "tests/datasets/test_util.h"

namespace afb::data {
namespace {

using ::testing::HasSubstr;
using testing_util::MakeToyDataset;
using testing_util::TempDir;

// The message of the afb::Error that `fn` throws ("" if none).
template <typename Fn>
std::string ErrorOf(Fn&& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(OfflineDatasetTest, CppWriteCppReadRoundTrip) {
  const std::string path = TempDir("rt") + "/toy.hdf5";
  OfflineDataset d = MakeToyDataset(250, 5, 2);
  d.next_observations = d.observations;
  d.nq = 3;
  d.nv = 2;
  d.goal_dim = 2;
  d.qpos.assign(250 * 3, 1.5f);
  d.qvel.assign(250 * 2, -2.0f);
  d.goals.assign(250 * 2, 0.25f);
  d.metadata["algorithm"] = std::string("SAC");
  d.metadata["policy/fc0/weight"] = FloatArray{{2, 3}, {1, 2, 3, 4, 5, 6}};
  d.metadata["afbench/temperature"] = 0.5;
  WriteDataset(path, d);

  const OfflineDataset r = ReadDataset(path);
  EXPECT_EQ(r.size, 250);
  EXPECT_EQ(r.obs_dim, 5);
  EXPECT_EQ(r.act_dim, 2);
  EXPECT_EQ(r.observations, d.observations);
  EXPECT_EQ(r.actions, d.actions);
  EXPECT_EQ(r.rewards, d.rewards);
  EXPECT_EQ(r.terminals, d.terminals);
  EXPECT_EQ(r.timeouts, d.timeouts);
  EXPECT_FALSE(r.timeouts_synthesized);
  EXPECT_EQ(r.next_observations, d.next_observations);
  EXPECT_EQ(r.nq, 3);
  EXPECT_EQ(r.nv, 2);
  EXPECT_EQ(r.goal_dim, 2);
  EXPECT_EQ(r.qpos, d.qpos);
  EXPECT_EQ(r.qvel, d.qvel);
  EXPECT_EQ(r.goals, d.goals);
  EXPECT_EQ(ContentHash(r), ContentHash(d));
  // Metadata: nested groups, strings, ints, floats, arrays; version stamped by the writer.
  EXPECT_EQ(std::get<std::string>(r.metadata.at("algorithm")), "SAC");
  EXPECT_EQ(std::get<FloatArray>(r.metadata.at("policy/fc0/weight")),
            (FloatArray{{2, 3}, {1, 2, 3, 4, 5, 6}}));
  EXPECT_EQ(std::get<double>(r.metadata.at("afbench/temperature")), 0.5);
  EXPECT_EQ(std::get<std::string>(r.metadata.at(kMetaRecipe)), "toy");
  EXPECT_EQ(std::get<int64_t>(r.metadata.at(kMetaSeed)), 7);
  EXPECT_EQ(std::get<std::string>(r.metadata.at(kMetaVersion)), AFB_VERSION);
}

TEST(OfflineDatasetTest, WrittenFilesAreChunkedGzipFletcher32AndAtomic) {
  const std::string dir = TempDir("storage");
  const std::string path = dir + "/toy.hdf5";
  WriteDataset(path, MakeToyDataset(100, 3, 1));
  const Hdf5File f = Hdf5File::OpenRead(path);
  for (const char* key : {"observations", "actions", "rewards", "terminals", "timeouts"}) {
    const H5DatasetInfo info = f.Describe(key);
    EXPECT_TRUE(info.chunked) << key;
    EXPECT_TRUE(info.gzip) << key;
    EXPECT_TRUE(info.fletcher32) << key;
  }
  EXPECT_EQ(f.Describe("terminals").dtype, "bool");
  EXPECT_EQ(f.Describe("observations").dtype, "float32");
  EXPECT_EQ(f.GetIntAttribute("", kAttrNumTransitions), 100);
  EXPECT_TRUE(f.GetStringAttribute("", kAttrContentHash).has_value());
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename(), "toy.hdf5");
    ++entries;
  }
  EXPECT_EQ(entries, 1);
}

TEST(OfflineDatasetTest, WriteRequiresProvenance) {
  OfflineDataset d = MakeToyDataset(10, 2, 1);
  d.metadata.erase(kMetaRecipe);
  const std::string path = TempDir("prov") + "/x.hdf5";
  EXPECT_THAT(ErrorOf([&] { WriteDataset(path, d); }), HasSubstr(kMetaRecipe));
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(OfflineDatasetTest, EmptyDatasetRoundTrips) {
  const std::string path = TempDir("empty") + "/e.hdf5";
  WriteDataset(path, MakeToyDataset(0, 4, 2));
  const OfflineDataset r = ReadDataset(path);
  EXPECT_EQ(r.size, 0);
  EXPECT_EQ(r.obs_dim, 4);
}

TEST(OfflineDatasetTest, CppWriteH5pyRead) {
  if (!testing_util::HaveH5py()) GTEST_SKIP() << "/usr/bin/python3 has no h5py";
  const std::string path = TempDir("h5py_read") + "/toy.hdf5";
  WriteDataset(path, MakeToyDataset(300, 6, 3));
  std::string out;
  EXPECT_EQ(testing_util::RunH5pyCheck("read " + path + " 300 6 3", &out), 0) << out;
}

class H5pyWriteTest : public ::testing::TestWithParam<const char*> {};

TEST_P(H5pyWriteTest, CppReadsWhatH5pyWrites) {
  if (!testing_util::HaveH5py()) GTEST_SKIP() << "/usr/bin/python3 has no h5py";
  const std::string variant = GetParam();
  const std::string path = TempDir(variant) + "/d4rl_like.hdf5";
  std::string out;
  ASSERT_EQ(testing_util::RunH5pyCheck("write " + path + " 260 4 2 " + variant, &out), 0) << out;

  const OfflineDataset r = ReadDataset(path);
  const OfflineDataset want = MakeToyDataset(260, 4, 2);
  EXPECT_EQ(r.size, 260);
  EXPECT_EQ(r.obs_dim, 4);
  EXPECT_EQ(r.act_dim, 2);
  EXPECT_EQ(r.observations, want.observations);
  EXPECT_EQ(r.actions, want.actions);
  EXPECT_EQ(r.rewards, want.rewards);
  EXPECT_EQ(r.terminals, want.terminals);
  EXPECT_EQ(r.nq, 2);
  EXPECT_EQ(r.nv, 1);
  if (variant == "notimeouts") {
    EXPECT_TRUE(r.timeouts_synthesized);
    EXPECT_EQ(r.timeouts, SynthesizeTimeouts(want.terminals, 1000));
  } else {
    EXPECT_FALSE(r.timeouts_synthesized);
    EXPECT_EQ(r.timeouts, want.timeouts);
  }
  EXPECT_EQ(std::get<std::string>(r.metadata.at("algorithm")), "SAC");
  EXPECT_EQ(std::get<int64_t>(r.metadata.at("iteration")), 42);
  EXPECT_EQ(std::get<std::string>(r.metadata.at("policy/nonlinearity")), "relu");
  EXPECT_EQ(std::get<FloatArray>(r.metadata.at("policy/fc0/weight")).shape,
            (std::vector<int64_t>{4, 4}));
}

INSTANTIATE_TEST_SUITE_P(Variants, H5pyWriteTest,
                         ::testing::Values("d4rl", "replay", "notimeouts"));

TEST(SynthesizeTimeoutsTest, FollowsD4rlCounter) {
  // No terminals: the first episode is 1000 steps, later ones 999 (D4RL's counter quirk).
  std::vector<uint8_t> terminals(3000, 0);
  const auto t = SynthesizeTimeouts(terminals, 1000);
  std::vector<int> ends;
  for (int i = 0; i < 3000; ++i)
    if (t[i]) ends.push_back(i);
  EXPECT_EQ(ends, (std::vector<int>{999, 1998, 2997}));
  // A terminal restarts the counter; it is not also marked a timeout.
  terminals.assign(20, 0);
  terminals[2] = 1;
  const auto u = SynthesizeTimeouts(terminals, 5);
  EXPECT_EQ(u, (std::vector<uint8_t>{0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0}));
}

TEST(OfflineDatasetTest, ReadOptionsSkipArrays) {
  const std::string path = TempDir("opts") + "/toy.hdf5";
  WriteDataset(path, MakeToyDataset(50, 3, 2));
  ReadOptions o;
  o.actions = false;
  o.observations = false;
  const OfflineDataset r = ReadDataset(path, o);
  EXPECT_TRUE(r.actions.empty());
  EXPECT_TRUE(r.observations.empty());
  EXPECT_EQ(r.obs_dim, 3);
  EXPECT_EQ(r.rewards.size(), 50u);
}

// --- bad files: one line naming the file and the problem ---

class BadFileTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = TempDir("bad"); }
  std::string Path(const std::string& name) { return dir_ + "/" + name; }
  // A file with the core keys written by hand, so each can be broken.
  void WriteRaw(const std::string& path, int64_t n_obs, int64_t n_act, int obs_dim,
                bool with_actions, float poison = 0.0f) {
    Hdf5File f = Hdf5File::Create(path);
    std::vector<float> obs(n_obs * obs_dim, 1.0f);
    if (poison != 0.0f || std::isnan(poison)) obs[obs_dim * 3 + 1] = poison;
    std::vector<float> act(n_act * 2, 0.5f);
    std::vector<float> rew(n_obs, 1.0f);
    std::vector<uint8_t> flags(n_obs, 0);
    f.WriteFloats("observations", obs.data(), {n_obs, obs_dim});
    if (with_actions) f.WriteFloats("actions", act.data(), {n_act, 2});
    f.WriteFloats("rewards", rew.data(), {n_obs});
    f.WriteBools("terminals", flags.data(), n_obs);
    f.WriteBools("timeouts", flags.data(), n_obs);
    f.Close();
  }
  std::string dir_;
};

TEST_F(BadFileTest, MissingFile) {
  const std::string p = Path("nope.hdf5");
  const std::string msg = ErrorOf([&] { ReadDataset(p); });
  EXPECT_EQ(msg, p + ": no such file");
}

TEST_F(BadFileTest, Garbage) {
  const std::string p = Path("garbage.hdf5");
  WriteFileAtomic(p, std::string(4096, 'x'));
  const std::string msg = ErrorOf([&] { ReadDataset(p); });
  EXPECT_THAT(msg, HasSubstr(p));
  EXPECT_THAT(msg, HasSubstr("file signature not found"));
  EXPECT_EQ(msg.find('\n'), std::string::npos);
}

TEST_F(BadFileTest, Truncated) {
  const std::string p = Path("trunc.hdf5");
  WriteDataset(p, MakeToyDataset(2000, 8, 2));
  std::filesystem::resize_file(p, std::filesystem::file_size(p) / 2);
  const std::string msg = ErrorOf([&] { ReadDataset(p); });
  EXPECT_THAT(msg, HasSubstr(p));
  EXPECT_THAT(msg, HasSubstr("truncated file"));
}

TEST_F(BadFileTest, MissingKey) {
  const std::string p = Path("nokey.hdf5");
  WriteRaw(p, 40, 40, 3, /*with_actions=*/false);
  EXPECT_EQ(ErrorOf([&] { ReadDataset(p); }), p + ": missing key 'actions'");
}

TEST_F(BadFileTest, MismatchedN) {
  const std::string p = Path("mismatch.hdf5");
  WriteRaw(p, 40, 39, 3, true);
  EXPECT_EQ(ErrorOf([&] { ReadDataset(p); }),
            p + ": mismatched N: 'actions' has 39 rows but 'observations' has 40");
}

TEST_F(BadFileTest, NaNValues) {
  const std::string p = Path("nan.hdf5");
  WriteRaw(p, 40, 40, 3, true, std::numeric_limits<float>::quiet_NaN());
  EXPECT_EQ(ErrorOf([&] { ReadDataset(p); }),
            p + ": 'observations' has 1 non-finite values (first: NaN at row 3, column 1)");
}

TEST_F(BadFileTest, IncompleteFileByRecordedN) {
  const std::string p = Path("short.hdf5");
  WriteRaw(p, 40, 40, 3, true);
  // Forge the attribute, as if the arrays had been cut short after it was written.
  H5Id fid(H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
  ASSERT_GE(fid.get(), 0);
  {
    H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
    H5Id attr(H5Acreate2(fid.get(), kAttrNumTransitions, H5T_STD_I64LE, space.get(), H5P_DEFAULT,
                         H5P_DEFAULT),
              H5Aclose);
    const int64_t n = 1000;
    H5Awrite(attr.get(), H5T_NATIVE_INT64, &n);
  }
  fid.Reset();
  EXPECT_EQ(ErrorOf([&] { ReadDataset(p); }),
            p + ": incomplete file: it records afbench_num_transitions = 1000 but "
                "'observations' has 40 rows");
}

// Offset and size of the first stored chunk of `key`.
std::pair<haddr_t, hsize_t> FirstChunk(const std::string& path, const std::string& key) {
  H5Id fid(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  H5Id ds(H5Dopen2(fid.get(), key.c_str(), H5P_DEFAULT), H5Dclose);
  H5Id space(H5Dget_space(ds.get()), H5Sclose);
  hsize_t offset[2];
  unsigned mask = 0;
  haddr_t addr = 0;
  hsize_t size = 0;
  EXPECT_GE(H5Dget_chunk_info(ds.get(), space.get(), 0, offset, &mask, &addr, &size), 0);
  return {addr, size};
}

TEST_F(BadFileTest, FlippedBytesInsideAChunk) {
  const std::string p = Path("flipped.hdf5");
  WriteDataset(p, MakeToyDataset(5000, 8, 2));
  const auto [addr, size] = FirstChunk(p, "observations");
  ASSERT_GT(size, 16u);
  {
    std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(static_cast<std::streamoff>(addr + size / 2));
    char c = 0;
    f.read(&c, 1);
    c = static_cast<char>(c ^ 0x5a);
    f.seekp(static_cast<std::streamoff>(addr + size / 2));
    f.write(&c, 1);
  }
  const std::string msg = ErrorOf([&] { ReadDataset(p); });
  EXPECT_EQ(msg, p + ": cannot read 'observations': data error detected by Fletcher32 checksum");
}

TEST_F(BadFileTest, MultipleProblemsStayOnOneLine) {
  const std::string p = Path("multi.hdf5");
  WriteRaw(p, 40, 39, 3, true, std::numeric_limits<float>::infinity());
  const std::string msg = ErrorOf([&] { ReadDataset(p); });
  EXPECT_THAT(msg, HasSubstr(p + ": mismatched N"));
  EXPECT_THAT(msg, HasSubstr("and 1 more problem"));
  EXPECT_EQ(msg.find('\n'), std::string::npos);
  std::vector<std::string> problems;
  ReadDatasetCollecting(p, ReadOptions{}, &problems);
  ASSERT_EQ(problems.size(), 2u);
  EXPECT_THAT(problems[1], HasSubstr("first: inf at row 3, column 1"));
}

TEST_F(BadFileTest, WrongDtype) {
  const std::string p = Path("dtype.hdf5");
  {
    Hdf5File f = Hdf5File::Create(p);
    f.WriteString("observations", "not an array");
    f.Close();
  }
  std::vector<std::string> problems;
  ReadDatasetCollecting(p, ReadOptions{}, &problems);
  EXPECT_THAT(problems, ::testing::Contains(p + ": missing key 'actions'"));
  EXPECT_THAT(problems, ::testing::Contains(p + ": 'observations' is a scalar, expected an array"));
}

}  // namespace
}  // namespace afb::data
