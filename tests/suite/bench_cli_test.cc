// afbench bench as a user runs it: a quick env-only table, and the bad inputs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "core/atomic_file.h"
#include "tests/run_command.h"

namespace {

namespace fs = std::filesystem;
using Result = afb::testing_util::CommandResult;

Result RunCli(const std::string& args) {
  return afb::testing_util::RunCommand(std::string(AFB_BINARY) + " " + args);
}

fs::path TempDir(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("afb_bench_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

void ExpectOneLine(const Result& r) {
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << "expected exactly one line:\n" << r.out;
}

TEST(BenchCliTest, QuickEnvTableHasRowsMachineLoadAndBareLoopRatio) {
  const fs::path dir = TempDir("quick");
  const std::string out = (dir / "timing.md").string();
  const Result r = RunCli("bench --quick --suites env --no-torch --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string md = afb::ReadFile(out);
  EXPECT_NE(md.find("./afbench bench --quick --suites env --no-torch --out " + out),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("- Machine: "), std::string::npos) << md;
  EXPECT_NE(md.find(" cores), "), std::string::npos) << md;
  EXPECT_NE(md.find("- Load average (1, 5, 15 min): "), std::string::npos) << md;
  EXPECT_NE(md.find("- Threads: 1, 2."), std::string::npos) << md;
  EXPECT_NE(md.find("PyTorch peers: not run (--no-torch)"), std::string::npos) << md;
  // the peak is measured in every run
  EXPECT_NE(md.find("## fp32 peak"), std::string::npos) << md;
  EXPECT_NE(md.find("| Step / bare |"), std::string::npos) << md;
  for (const char* env : {"halfcheetah", "hopper", "walker2d", "maze2d-medium", "antmaze-medium"})
    for (const char* row : {", N = 1 | 1 | ", ", N = 64 | 2 | "}) {
      const std::string prefix = std::string("| ") + env + row;
      const size_t at = md.find(prefix);
      ASSERT_NE(at, std::string::npos) << prefix << "\n" << md;
      const std::string line = md.substr(at, md.find('\n', at) - at);
      EXPECT_NE(line.find("×** |"), std::string::npos) << "no Step / bare ratio: " << line;
      EXPECT_EQ(line.find("| — | — |"), std::string::npos) << "missing values: " << line;
    }
  EXPECT_EQ(md.find("## SAC"), std::string::npos) << md;
  // the raw JSON beside it, and no staging folder left
  EXPECT_TRUE(fs::exists(dir / "bench/timing/env.json"));
  EXPECT_TRUE(fs::exists(dir / "bench/timing/peak.json"));
  EXPECT_TRUE(fs::exists(dir / "bench/timing/run.json"));
  EXPECT_FALSE(fs::exists(dir / "bench/timing/env.log"));
  for (const auto& e : fs::directory_iterator(dir / "bench"))
    EXPECT_EQ(e.path().filename(), "timing") << e.path();
  fs::remove_all(dir);
}

TEST(BenchCliTest, UnknownSuiteIsOneLineAndNonZero) {
  const Result r = RunCli("bench --suites env,gpu --out /tmp/afb_bench_never.md");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("unknown suite 'gpu' (known: env, nn, sac, planner, tt, all)"),
            std::string::npos)
      << r.out;
  ExpectOneLine(r);
  EXPECT_FALSE(fs::exists("/tmp/afb_bench_never.md"));
}

// --json-dir replaces only afbench's own bench output: a folder of the user's is refused and left
// as it was.
TEST(BenchCliTest, JsonDirThatIsNotBenchOutputIsRefused) {
  const fs::path dir = TempDir("jsondir");
  afb::WriteFileAtomic((dir / "mine.txt").string(), "my notes");
  const Result r = RunCli("bench --suites env --quick --no-torch --json-dir " + dir.string() +
                          " --out " + (dir / "t.md").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("is not a folder of afbench bench output"), std::string::npos) << r.out;
  ExpectOneLine(r);
  EXPECT_EQ(afb::ReadFile((dir / "mine.txt").string()), "my notes");
  EXPECT_FALSE(fs::exists(dir / "t.md"));
  fs::remove_all(dir);
}

TEST(BenchCliTest, BadThreadCountIsOneLine) {
  const Result r = RunCli("bench --threads 1,4 --out /tmp/afb_bench_never.md");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("--threads 4"), std::string::npos) << r.out;
  ExpectOneLine(r);
}

TEST(BenchCliTest, MissingBenchBinaryIsNamedWithHowToBuildIt) {
  // a copy of afbench in a folder with no bench/ beside it
  const fs::path dir = TempDir("nobin");
  fs::copy_file(AFB_BINARY, dir / "afbench");
  fs::permissions(dir / "afbench", fs::perms::owner_all);
  const Result r = afb::testing_util::RunCommand(
      (dir / "afbench").string() + " bench --suites env --out " + (dir / "t.md").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("missing benchmark binary " + (dir / "bench").string() + "/"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("--target benches"), std::string::npos) << r.out;
  ExpectOneLine(r);
  EXPECT_FALSE(fs::exists(dir / "t.md"));
  fs::remove_all(dir);
}

}  // namespace
