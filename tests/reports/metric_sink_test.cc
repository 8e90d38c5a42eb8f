#include "reports/metric_sink.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "core/atomic_file.h"
#include "core/error.h"

namespace afb::reports {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("afb_rep_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

TEST(MetricSinkTest, RoundTripAndResumeDropsRowsAfterTheCheckpoint) {
  const std::string dir = TempDir("sink");
  const std::string path = dir + "/run/progress.csv";
  {
    MetricSink sink(path, "hopper-medium", "SAC", 3, -1);
    for (int step = 1000; step <= 5000; step += 1000)
      sink.Log(step, "eval/return", step * 0.5, 1.0);
    sink.Flush();
  }
  auto rows = ReadMetrics(path);
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[2].task, "hopper-medium");
  EXPECT_EQ(rows[2].method, "SAC");
  EXPECT_EQ(rows[2].seed, 3);
  EXPECT_EQ(rows[2].env_step, 3000);
  EXPECT_DOUBLE_EQ(rows[2].value, 1500.0);
  {
    MetricSink resumed(path, "hopper-medium", "SAC", 3, 3000);
    resumed.Log(4000, "eval/return", 7.0, 2.0);
  }
  rows = ReadMetrics(path);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[3].env_step, 4000);
  EXPECT_DOUBLE_EQ(rows[3].value, 7.0);
  EXPECT_EQ(ReadMetricsTree(dir).size(), 4u);
  fs::remove_all(dir);
}

TEST(MetricSinkTest, TornLastLineIsIgnoredOtherDamageIsReported) {
  const std::string dir = TempDir("torn");
  const std::string path = dir + "/progress.csv";
  WriteFileAtomic(path, std::string(kMetricHeader) + "\nt,m,0,10,r,1.5,0.1\nt,m,0,20,r,2.");
  EXPECT_EQ(ReadMetrics(path).size(), 1u);
  WriteFileAtomic(path, std::string(kMetricHeader) + "\nt,m,zero,10,r,1.5,0.1\nt,m,0,20,r,2,1\n");
  EXPECT_THROW(ReadMetrics(path), Error);
  WriteFileAtomic(path, "not,a,metrics,file\n");
  EXPECT_THROW(ReadMetrics(path), Error);
  fs::remove_all(dir);
}

// A full disk (here a file-size limit, so writes fail with EFBIG as they would with ENOSPC)
// must fail the Log that could not write its row, with one line naming the file and the cause,
// not lose rows silently.
TEST(MetricSinkTest, FullDiskFailsTheAppendNamingTheFile) {
  const std::string dir = TempDir("full");
  const std::string path = dir + "/runs/x/progress.csv";
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    ::signal(SIGXFSZ, SIG_IGN);
    const rlimit rl{2000, 2000};
    ::setrlimit(RLIMIT_FSIZE, &rl);
    std::string message = "all rows appended";
    int code = 0;
    try {
      MetricSink sink(path, "hopper-medium", "SAC", 0, -1);
      for (int step = 1; step <= 200; ++step)
        sink.Log(int64_t{step} * 1000, "eval/return", step, 1.0);
      sink.Flush();
    } catch (const Error& e) {
      message = e.what();
      code = 1;
    }
    [[maybe_unused]] const ssize_t n = ::write(fds[1], message.data(), message.size());
    ::_exit(code);
  }
  ::close(fds[1]);
  std::string out;
  char buf[1024];
  ssize_t n;
  while ((n = ::read(fds[0], buf, sizeof(buf))) > 0) out.append(buf, static_cast<size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1) << out;
  EXPECT_EQ(out, "cannot append to " + path + ": File too large");
  // What reached the file reads back (a torn last row is skipped): fewer than the 200 rows.
  const auto rows = ReadMetrics(path);
  EXPECT_GT(rows.size(), 10u);
  EXPECT_LT(rows.size(), 200u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace afb::reports
