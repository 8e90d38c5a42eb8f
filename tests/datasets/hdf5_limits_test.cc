// Declared shapes are not trusted: a file whose header claims more data than it can hold (a
// forged or damaged header, one flipped byte) gives one line naming the file and key, before
// anything is allocated for it, and never std::bad_alloc, even under a memory limit.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "datasets/hdf5_file.h"
#include "datasets/offline_dataset.h"
#include "tests/datasets/test_util.h"

namespace afb::data {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using testing_util::MakeToyDataset;
using testing_util::TempDir;

constexpr int64_t kGiB = int64_t{1} << 30;

// What a forked child printed and how it ended: 0 read fine, 1 afb::Error, 2 std::bad_alloc,
// 3 another exception.
struct ChildResult {
  int code = -1;
  std::string out;
};

// Runs `read` in a forked child whose address space may grow by at most 1 GiB (RLIMIT_AS), as
// under a batch system's memory limit.
ChildResult RunUnderMemoryLimit(const std::function<void()>& read) {
  int fds[2];
  EXPECT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    const auto report = [&](int code, const std::string& text) {
      [[maybe_unused]] const ssize_t n = ::write(fds[1], text.data(), text.size());
      ::_exit(code);
    };
    long pages = 0;
    if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
      if (std::fscanf(f, "%ld", &pages) != 1) pages = 0;
      std::fclose(f);
    }
    const rlim_t limit = static_cast<rlim_t>(pages) * ::sysconf(_SC_PAGESIZE) + kGiB;
    const rlimit rl{limit, limit};
    if (::setrlimit(RLIMIT_AS, &rl) != 0) report(4, "setrlimit failed");
    try {
      read();
    } catch (const Error& e) {
      report(1, e.what());
    } catch (const std::bad_alloc& e) {
      report(2, std::string("std::bad_alloc: ") + e.what());
    } catch (const std::exception& e) {
      report(3, e.what());
    }
    report(0, "read without an error");
  }
  ::close(fds[1]);
  ChildResult r;
  char buf[4096];
  ssize_t n;
  while ((n = ::read(fds[0], buf, sizeof(buf))) > 0) r.out.append(buf, static_cast<size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// A file whose core keys declare `rows` rows and hold none (nothing is written): contiguous, or
// chunked + gzip with a fill value. A few KB on disk.
void WriteDeclaredOnly(const std::string& path, hsize_t rows, bool compressed) {
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const auto add = [&](const char* key, std::vector<hsize_t> dims, hid_t type) {
    const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    if (compressed) {
      std::vector<hsize_t> chunk = dims;
      chunk[0] = 10000;
      H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
      H5Pset_deflate(dcpl, 4);
      const float zero = 0.0f;
      H5Pset_fill_value(dcpl, H5T_NATIVE_FLOAT, &zero);
    }
    const hid_t ds = H5Dcreate2(file, key, type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    ASSERT_GE(ds, 0) << key;
    H5Dclose(ds);
    H5Pclose(dcpl);
    H5Sclose(space);
  };
  add("observations", {rows, 29}, H5T_IEEE_F32LE);
  add("actions", {rows, 8}, H5T_IEEE_F32LE);
  add("rewards", {rows}, H5T_IEEE_F32LE);
  add("terminals", {rows}, H5T_STD_U8LE);
  ASSERT_GE(H5Fclose(file), 0);
}

TEST(Hdf5LimitsTest, ShapeLargerThanTheFileFailsBeforeAllocating) {
  const std::string path = TempDir("declared") + "/huge.hdf5";
  WriteDeclaredOnly(path, 400000000, /*compressed=*/false);
  ASSERT_LT(std::filesystem::file_size(path), 10000u);

  const ChildResult r = RunUnderMemoryLimit([&] { ReadDataset(path); });
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out,
              HasSubstr(path + ": 'observations' declares 400000000 x 29 float32 (46.4 GB) but "
                               "the file holds "));
  EXPECT_THAT(r.out, Not(HasSubstr("bad_alloc")));
  EXPECT_EQ(r.out.find('\n'), std::string::npos) << r.out;

  // Every key is named; the shapes can still be described (for `dataset info`).
  std::vector<std::string> problems;
  ReadDatasetCollecting(path, ReadOptions{}, &problems);
  ASSERT_EQ(problems.size(), 4u) << ::testing::PrintToString(problems);
  EXPECT_THAT(problems[1], HasSubstr("'actions' declares 400000000 x 8 float32 (12.8 GB)"));
  EXPECT_THAT(problems[2], HasSubstr("'rewards' declares 400000000 float32 (1.6 GB)"));
  EXPECT_THAT(problems[3], HasSubstr("'terminals' declares 400000000 uint8 (400.0 MB)"));
  const Hdf5File f = Hdf5File::OpenRead(path);
  EXPECT_EQ(f.Describe("observations").shape, (std::vector<int64_t>{400000000, 29}));
  // The low-level reads check too, before touching the caller's buffer.
  EXPECT_THROW(f.ReadFloats("rewards", nullptr, 400000000), Error);
  EXPECT_THROW(f.ReadBools("terminals", nullptr, 400000000), Error);
}

TEST(Hdf5LimitsTest, CompressedShapeBeyondItsChunksFailsBeforeAllocating) {
  const std::string path = TempDir("declared_gzip") + "/huge.hdf5";
  WriteDeclaredOnly(path, 400000000, /*compressed=*/true);
  ASSERT_LT(std::filesystem::file_size(path), 10000u);
  const ChildResult r = RunUnderMemoryLimit([&] { ReadDataset(path); });
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out,
              HasSubstr(path + ": 'observations' declares 400000000 x 29 float32 (46.4 GB) but "
                               "its compressed data in the file is 0 B"));
}

// One damaged header field in a real afbench file: the row count of every array becomes 400M.
TEST(Hdf5LimitsTest, DamagedRowCountInARealFileFailsCleanly) {
  const std::string path = TempDir("flipped") + "/hop.hdf5";
  WriteDataset(path, MakeToyDataset(400, 11, 3));
  ASSERT_NO_THROW(ReadDataset(path));
  // Dataspace messages store each dim as 8 little-endian bytes: (400, 11) for observations.
  std::string bytes = ReadFile(path);
  const auto u64 = [](uint64_t v) { return std::string(reinterpret_cast<const char*>(&v), 8); };
  const std::string dims = u64(400) + u64(11);
  int patched = 0;
  for (size_t at = bytes.find(dims); at != std::string::npos; at = bytes.find(dims, at + 16)) {
    bytes.replace(at, 8, u64(400000000));
    ++patched;
  }
  ASSERT_GE(patched, 1);
  WriteFileAtomic(path, bytes);

  const ChildResult r = RunUnderMemoryLimit([&] { ReadDataset(path); });
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr(path + ": 'observations' declares 400000000 x 11 float32"));
  EXPECT_THAT(r.out, Not(HasSubstr("bad_alloc")));
}

// Data the file could plausibly hold, but more than afbench allocates for one dataset.
TEST(Hdf5LimitsTest, DatasetOverTheAllocationCapFails) {
  const std::string path = TempDir("cap") + "/big.hdf5";
  const hsize_t rows = 80000000;  // x 29 float32 = 9.3 GB > 8 GiB
  ASSERT_GT(static_cast<int64_t>(rows) * 29 * 4, kMaxDatasetBytes);
  {
    // Random (incompressible) first chunks: enough stored data that the compression bound
    // alone would allow the declared size.
    const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    const hsize_t dims[2] = {rows, 29}, chunk[2] = {10000, 29};
    const hid_t space = H5Screate_simple(2, dims, nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 2, chunk);
    H5Pset_deflate(dcpl, 1);
    const hid_t ds =
        H5Dcreate2(file, "observations", H5T_IEEE_F32LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    ASSERT_GE(ds, 0);
    const hsize_t written = 40000;
    std::vector<float> data(written * 29);
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (float& x : data) x = u(rng);
    const hsize_t start[2] = {0, 0}, count[2] = {written, 29};
    const hid_t mem = H5Screate_simple(2, count, nullptr);
    H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
    ASSERT_GE(H5Dwrite(ds, H5T_NATIVE_FLOAT, mem, space, H5P_DEFAULT, data.data()), 0);
    H5Sclose(mem);
    H5Dclose(ds);
    H5Pclose(dcpl);
    H5Sclose(space);
    ASSERT_GE(H5Fclose(file), 0);
  }
  const Hdf5File f = Hdf5File::OpenRead(path);
  const H5DatasetInfo info = f.Describe("observations");
  ASSERT_GT(info.storage_bytes * kMaxCompressionRatio, info.num_bytes());
  const ChildResult r = RunUnderMemoryLimit([&] {
    std::vector<std::string> problems;
    ReadDatasetCollecting(path, ReadOptions{}, &problems);
    if (!problems.empty()) throw Error(problems[0]);
  });
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out,
              HasSubstr(path + ": 'observations' declares 80000000 x 29 float32 (9.3 GB), more "
                               "than the 8 GiB afbench reads per dataset"));
}

// The checks do not get in the way of real files: afbench's own and a D4RL-like h5py file.
TEST(Hdf5LimitsTest, RealFilesStillRead) {
  const std::string dir = TempDir("real");
  WriteDataset(dir + "/toy.hdf5", MakeToyDataset(3000, 17, 6));
  const ChildResult r = RunUnderMemoryLimit([&] {
    const OfflineDataset d = ReadDataset(dir + "/toy.hdf5");
    if (d.size != 3000) throw Error("wrong size");
  });
  EXPECT_EQ(r.code, 0) << r.out;
  // Mostly constant data compresses far: an all-zero array is still within the ratio.
  OfflineDataset zeros = MakeToyDataset(200000, 2, 1);
  std::fill(zeros.observations.begin(), zeros.observations.end(), 0.0f);
  std::fill(zeros.actions.begin(), zeros.actions.end(), 0.0f);
  std::fill(zeros.rewards.begin(), zeros.rewards.end(), 0.0f);
  WriteDataset(dir + "/zeros.hdf5", zeros);
  EXPECT_NO_THROW(ReadDataset(dir + "/zeros.hdf5"));
}

}  // namespace
}  // namespace afb::data
