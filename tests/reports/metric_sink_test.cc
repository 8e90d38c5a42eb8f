#include "reports/metric_sink.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "suite/core/atomic_file.h"
#include "suite/core/error.h"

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

}  // namespace
}  // namespace afb::reports
