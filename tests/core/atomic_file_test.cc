#include "suite/core/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "suite/core/error.h"

namespace afb {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("afb_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}

TEST(AtomicFileTest, WriteCreatesParentsAndLeavesNoTemporary) {
  const fs::path dir = TempDir("atomic");
  const std::string path = (dir / "a" / "b" / "file.bin").string();
  WriteFileAtomic(path, "hello");
  EXPECT_EQ(ReadFile(path), "hello");
  WriteFileAtomic(path, std::string(100000, 'x'));
  EXPECT_EQ(ReadFile(path).size(), 100000u);
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir / "a" / "b")) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1);
  fs::remove_all(dir);
}

TEST(AtomicFileTest, UncommittedAtomicPathKeepsTheOldFile) {
  const fs::path dir = TempDir("atomic_path");
  const std::string path = (dir / "data.h5").string();
  WriteFileAtomic(path, "old");
  {
    AtomicPath tmp(path);
    WriteFileAtomic(tmp.tmp_path() + ".inner", "x");  // unrelated file, just to use the folder
    fs::remove(tmp.tmp_path() + ".inner");
    std::FILE* f = std::fopen(tmp.tmp_path().c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fputs("new", f);
    std::fclose(f);
    // no Commit(): an interrupted writer
  }
  EXPECT_EQ(ReadFile(path), "old");
  EXPECT_FALSE(fs::exists(path + ".tmp." + std::to_string(::getpid())));
  {
    AtomicPath tmp(path);
    std::FILE* f = std::fopen(tmp.tmp_path().c_str(), "wb");
    std::fputs("new", f);
    std::fclose(f);
    tmp.Commit();
  }
  EXPECT_EQ(ReadFile(path), "new");
  fs::remove_all(dir);
}

TEST(AtomicFileTest, MissingFileNamesThePath) {
  try {
    ReadFile("/nonexistent/afbench/file");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/afbench/file"), std::string::npos);
  }
}

}  // namespace
}  // namespace afb
