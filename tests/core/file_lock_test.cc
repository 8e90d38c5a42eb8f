#include "core/file_lock.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "core/error.h"

namespace afb {
namespace {

namespace fs = std::filesystem;

fs::path LockDir(const char* name) {
  const fs::path dir = fs::temp_directory_path() /
                       (std::string("afb_lock_") + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

// flock belongs to an open file description: a second FileLock on the same path conflicts even
// within one process, which lets a test play both processes.
TEST(FileLockTest, SecondTryFailsNamingTheHolderUntilTheFirstGoes) {
  const fs::path dir = LockDir("try");
  const std::string path = (dir / "sub" / "x.lock").string();  // its folder is made
  {
    const FileLock first(path, FileLock::Mode::kTry);
    ASSERT_TRUE(first.held());
    const FileLock second(path, FileLock::Mode::kTry);
    EXPECT_FALSE(second.held());
    EXPECT_EQ(second.holder(), std::to_string(::getpid()));
  }
  const FileLock third(path, FileLock::Mode::kTry);
  EXPECT_TRUE(third.held());
  fs::remove_all(dir);
}

TEST(FileLockTest, MovedLockStaysHeldAndReleasesOnce) {
  const fs::path dir = LockDir("move");
  const std::string path = (dir / "x.lock").string();
  FileLock a(path, FileLock::Mode::kTry);
  ASSERT_TRUE(a.held());
  FileLock b = std::move(a);
  EXPECT_TRUE(b.held());
  EXPECT_FALSE(FileLock(path, FileLock::Mode::kTry).held());
  b = FileLock(path + ".other", FileLock::Mode::kTry);  // the first lock goes here
  EXPECT_TRUE(b.held());
  EXPECT_TRUE(FileLock(path, FileLock::Mode::kTry).held());
  fs::remove_all(dir);
}

TEST(FileLockTest, WaitBlocksUntilTheHolderLetsGo) {
  const fs::path dir = LockDir("wait");
  const std::string path = (dir / "x.lock").string();
  auto first = std::make_unique<FileLock>(path, FileLock::Mode::kTry);
  ASSERT_TRUE(first->held());
  std::atomic<bool> got{false};
  std::thread waiter([&] {
    const FileLock second(path, FileLock::Mode::kWait);
    got = second.held();
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_FALSE(got.load());  // still waiting
  first.reset();
  waiter.join();
  EXPECT_TRUE(got.load());
  fs::remove_all(dir);
}

TEST(FileLockTest, UnopenableFileIsAnError) {
  EXPECT_THROW(FileLock("/proc/afb-no-such-dir/x.lock", FileLock::Mode::kTry), Error);
}

}  // namespace
}  // namespace afb
