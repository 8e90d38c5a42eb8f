#include "core/atomic_file.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "core/error.h"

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

// A pid that was a process a moment ago and is none now (a reaped child).
pid_t DeadPid() {
  const pid_t pid = ::fork();
  if (pid == 0) ::_exit(0);
  ::waitpid(pid, nullptr, 0);
  return pid;
}

void Touch(const std::string& path, const std::string& text = "partial") {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr) << path;
  std::fputs(text.c_str(), f);
  std::fclose(f);
}

// A writer killed between writing its temporary and renaming it leaves <file>.tmp.<pid>; the
// next atomic write of that file removes it. Only that exact name of a dead pid goes: live
// writers, other targets and look-alike names stay.
TEST(AtomicFileTest, WritingRemovesStaleTemporariesOfDeadWriters) {
  const fs::path dir = TempDir("stale");
  fs::create_directories(dir);
  const std::string x = (dir / "x").string();
  const std::string dead = std::to_string(DeadPid());
  ASSERT_NE(::kill(std::stoi(dead), 0), 0);
  const std::string live = std::to_string(::getppid());  // alive: it is running this test
  const std::vector<std::string> kept = {
      // live writers
      x + ".tmp." + live,
      x + ".tmp.1",
      // not afbench's name for x
      x + ".tmp.note",
      x + ".tmp." + dead + ".1",
      x + ".tmp.0" + dead,
      x + ".tmp.-" + dead,
      x + ".tmp.",
      x + ".tmp" + dead,
      x + "x.tmp." + dead,
      // another target's
      (dir / "y").string() + ".tmp." + dead,
  };
  for (const std::string& p : kept) Touch(p);
  Touch(x + ".tmp." + dead);
  WriteFileAtomic(x, "new");
  EXPECT_EQ(ReadFile(x), "new");
  EXPECT_FALSE(fs::exists(x + ".tmp." + dead));
  for (const std::string& p : kept) EXPECT_TRUE(fs::exists(p)) << p;

  // The same for writers through AtomicPath (HDF5 files, checkpoints).
  const std::string h5 = (dir / "data.h5").string();
  Touch(h5 + ".tmp." + dead);
  Touch(h5 + ".tmp." + live);
  {
    AtomicPath target(h5);
    Touch(target.tmp_path(), "new");
    target.Commit();
  }
  EXPECT_FALSE(fs::exists(h5 + ".tmp." + dead));
  EXPECT_TRUE(fs::exists(h5 + ".tmp." + live));
  EXPECT_EQ(ReadFile(h5), "new");
  fs::remove_all(dir);
}

// A full disk (here a file-size limit: writes fail with EFBIG) fails the atomic write with one
// line naming the file, keeps the old contents and leaves no temporary.
TEST(AtomicFileTest, FullDiskFailsTheWriteAndKeepsTheOldFile) {
  const fs::path dir = TempDir("full");
  fs::create_directories(dir);
  const std::string path = (dir / "state.json").string();
  WriteFileAtomic(path, "old");
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::signal(SIGXFSZ, SIG_IGN);
    const rlimit rl{4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &rl);
    try {
      WriteFileAtomic(path, std::string(100000, 'x'));
    } catch (const Error& e) {
      const std::string want = "cannot write " + path + ": File too large";
      ::_exit(std::string(e.what()) == want ? 1 : 2);
    }
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1) << "0: the write succeeded; 2: another message";
  EXPECT_EQ(ReadFile(path), "old");
  EXPECT_FALSE(fs::exists(path + ".tmp." + std::to_string(pid)));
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
