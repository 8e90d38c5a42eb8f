#include "core/binary_io.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/atomic_file.h"

namespace afb {
namespace {

namespace fs = std::filesystem;

std::string TempFile(const std::string& name) {
  return (fs::temp_directory_path() / ("afb_bio_" + name + "_" + std::to_string(::getpid())))
      .string();
}

std::string ExpectLoadError(const std::string& path) {
  try {
    LoadBinaryFile(path, "AFBTEST1", 3, "test");
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error for " << path;
  return "";
}

TEST(BinaryIoTest, RoundTrip) {
  BinaryWriter w;
  w.Put<int32_t>(-5);
  w.Put<double>(2.5);
  w.PutVector(std::vector<float>{1, 2, 3});
  w.PutString("config");
  const std::string path = TempFile("rt");
  SaveBinaryFile(path, "AFBTEST1", 3, w.bytes());
  const std::string payload = LoadBinaryFile(path, "AFBTEST1", 3, "test");
  BinaryReader r(payload, path);
  EXPECT_EQ(r.Get<int32_t>(), -5);
  EXPECT_EQ(r.Get<double>(), 2.5);
  std::vector<float> v;
  r.GetVector(&v);
  EXPECT_EQ(v, (std::vector<float>{1, 2, 3}));
  EXPECT_EQ(r.GetString(), "config");
  EXPECT_EQ(r.Remaining(), 0u);
  EXPECT_THROW(r.Get<int>(), Error);
  fs::remove(path);
}

TEST(BinaryIoTest, RejectsTruncatedCorruptedWrongMagicAndVersion) {
  BinaryWriter w;
  w.PutVector(std::vector<double>(1000, 1.25));
  const std::string path = TempFile("bad");
  SaveBinaryFile(path, "AFBTEST1", 3, w.bytes());
  const std::string good = ReadFile(path);

  WriteFileAtomic(path, good.substr(0, good.size() - 100));
  EXPECT_NE(ExpectLoadError(path).find("truncated"), std::string::npos);

  std::string flipped = good;
  flipped[500] ^= 0x10;
  WriteFileAtomic(path, flipped);
  EXPECT_NE(ExpectLoadError(path).find("checksum"), std::string::npos);

  std::string magic = good;
  magic[0] = 'X';
  WriteFileAtomic(path, magic);
  EXPECT_NE(ExpectLoadError(path).find("not a test file"), std::string::npos);

  SaveBinaryFile(path, "AFBTEST1", 2, w.bytes());
  EXPECT_NE(ExpectLoadError(path).find("version 2"), std::string::npos);

  WriteFileAtomic(path, "tiny");
  EXPECT_NE(ExpectLoadError(path).find(path), std::string::npos);
  fs::remove(path);
}

TEST(BinaryIoTest, ChecksumSeesEveryByte) {
  std::string s(37, 'a');
  const uint64_t base = Checksum64(s.data(), s.size());
  for (size_t i = 0; i < s.size(); ++i) {
    std::string t = s;
    t[i] = 'b';
    EXPECT_NE(Checksum64(t.data(), t.size()), base) << "byte " << i;
  }
}

}  // namespace
}  // namespace afb
