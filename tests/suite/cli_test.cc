// Runs the afbench binary as a user would and checks output and exit codes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "core/atomic_file.h"
#include "reports/metric_sink.h"
#include "tests/run_command.h"

namespace {

using Result = afb::testing_util::CommandResult;

Result RunCli(const std::string& args) {
  return afb::testing_util::RunCommand(std::string(AFB_BINARY) + " " + args);
}

TEST(CliTest, HelpListsSubcommands) {
  const Result r = RunCli("--help");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("list"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("run"), std::string::npos) << r.out;
}

TEST(CliTest, ListShowsTasksEnvsDimsAndLimits) {
  const Result r = RunCli("list");
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* s : {"antmaze-umaze-diverse", "halfcheetah-medium-expert", "maze2d-large",
                        "walker2d", "antmaze-large"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
  for (const char* s : {"af-guide-sac", "AF-Guide[Imi]", "af-guide-tt"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
  // hopper: obs 11, act 3, limit 1000
  EXPECT_NE(r.out.find("hopper          locomotion    11    3   1000"), std::string::npos) << r.out;
}

TEST(CliTest, UnknownTaskIsOneLineAndNonZero) {
  const Result r = RunCli("run --task hopper-random");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("unknown task 'hopper-random'"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << "expected exactly one line:\n" << r.out;
}

TEST(CliTest, WrongFlagIsAnErrorNotACrash) {
  const Result r = RunCli("list --no-such-flag");
  EXPECT_NE(r.code, 0) << r.out;
  EXPECT_LT(r.code, 128) << r.out;
  EXPECT_NE(r.out.find("no-such-flag"), std::string::npos) << r.out;
}

// Runs `env_prefix afbench train <common> --run-dir clean` to the end, then the same into
// another folder killed with SIGKILL past its second checkpoint, then resumes that one: the metric
// values (time/* rows excepted) must equal the uninterrupted run's.
void ExpectSigkilledRunResumesBitwise(const std::filesystem::path& root,
                                      const std::string& env_prefix, const std::string& common) {
  namespace fs = std::filesystem;
  const std::string clean = (root / "clean").string(), killed = (root / "killed").string();
  const std::string bin = env_prefix + std::string(AFB_BINARY);
  const Result first = afb::testing_util::RunCommand(bin + common + clean);
  ASSERT_EQ(first.code, 0) << first.out;

  // Start the run, wait for a checkpoint past the first one, kill it mid-run.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string args = bin + common + killed + " >/dev/null 2>&1";
    execl("/bin/sh", "sh", "-c", ("exec " + args).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  const std::string latest = killed + "/checkpoint/LATEST";
  std::string at;
  for (int i = 0; i < 60000; ++i) {
    if (fs::exists(latest)) {
      at = afb::ReadFile(latest);
      if (!at.empty() && std::stoll(at) >= 500) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run finished before it could be killed";
  at = afb::ReadFile(latest);
  EXPECT_LT(std::stoll(at), 3000);

  const Result resumed = afb::testing_util::RunCommand(bin + common + killed);
  ASSERT_EQ(resumed.code, 0) << resumed.out;
  EXPECT_NE(resumed.out.find("(resumed)"), std::string::npos) << resumed.out;
  auto values = [](const std::string& dir) {
    std::vector<std::tuple<int64_t, std::string, double>> v;
    for (const auto& r : afb::reports::ReadMetrics(dir + "/progress.csv"))
      if (r.metric.rfind("time/", 0) != 0) v.emplace_back(r.env_step, r.metric, r.value);
    return v;
  };
  const auto a = values(clean), b = values(killed);
  EXPECT_GT(a.size(), 50u);
  EXPECT_EQ(a, b);
}

// A training run killed with SIGKILL and then resumed gives the same metric values as one that
// was never interrupted.
TEST(CliTest, SigkilledTrainRunResumesToIdenticalMetrics) {
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / ("afb_cli_kill_" + std::to_string(::getpid()));
  fs::remove_all(root);
  ExpectSigkilledRunResumesBitwise(
      root, "",
      " train --env hopper --seed 3 --steps 3000 --eval-every 250 --checkpoint-every 250"
      " --eval-episodes 2 --batch-size 32 --progress never --run-dir ");
  fs::remove_all(root);
}

// A run folder's config.json is the run: `train --run-dir DIR` alone runs what it says (a copy
// of it in a new folder gives the same rows), a flag that would change the run is refused in one
// line, and a key no afbench knows is refused with the file named.
TEST(CliTest, TrainRunDirAloneRunsItsConfigJson) {
  namespace fs = std::filesystem;
  const fs::path root =
      fs::temp_directory_path() / ("afb_cli_contract_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const std::string a = (root / "a").string(), b = (root / "b").string();
  Result r = RunCli(
      "train --env hopper --seed 4 --steps 600 --eval-every 200 --eval-episodes 2 "
      "--batch-size 32 --train-every 3 --progress never --run-dir " +
      a);
  ASSERT_EQ(r.code, 0) << r.out;
  fs::create_directories(b);
  fs::copy_file(a + "/config.json", b + "/config.json");
  r = RunCli("train --run-dir " + b + " --threads 2 --progress never");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto values = [](const std::string& dir) {
    std::vector<std::tuple<int64_t, std::string, double>> v;
    for (const auto& row : afb::reports::ReadMetrics(dir + "/progress.csv"))
      if (row.metric.rfind("time/", 0) != 0) v.emplace_back(row.env_step, row.metric, row.value);
    return v;
  };
  EXPECT_GT(values(a).size(), 10u);
  EXPECT_EQ(values(a), values(b));
  r = RunCli("train --run-dir " + b);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("already finished (600 env steps)"), std::string::npos) << r.out;
  r = RunCli("train --run-dir " + b + " --seed 5");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("afbench: error: --seed: the run in " + b +
                       " takes its settings from its config.json"),
            std::string::npos)
      << r.out;
  std::string text = afb::ReadFile(b + "/config.json");
  text.insert(text.find('{') + 1, "\n  \"reward_scale\": 2,");
  afb::WriteFileAtomic(b + "/config.json", text);
  r = RunCli("train --run-dir " + b);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("config.json: key 'reward_scale' is not one this afbench"),
            std::string::npos)
      << r.out;
  fs::remove_all(root);
}

// The same with a guided method: the planner's context and caches are in the checkpoint. The
// dataset and a tiny planner are made with the CLI in a private cache.
TEST(CliTest, SigkilledGuidedRunResumesToIdenticalMetrics) {
  namespace fs = std::filesystem;
  const fs::path root =
      fs::temp_directory_path() / ("afb_cli_kill_guided_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const std::string env = "env AFBENCH_DATA=" + (root / "data").string() +
                          " D4RL_DATASET_DIR=" + (root / "data").string() +
                          " AFBENCH_CACHE=" + (root / "cache").string() + " ";
  const std::string bin = env + std::string(AFB_BINARY);
  Result r = afb::testing_util::RunCommand(
      bin + " dataset make --task maze2d-umaze --size 3000 --num-envs 4");
  ASSERT_EQ(r.code, 0) << r.out;
  r = afb::testing_util::RunCommand(
      bin + " pretrain --task maze2d-umaze --planner afdt --updates 6 --progress never");
  ASSERT_EQ(r.code, 0) << r.out;
  ExpectSigkilledRunResumesBitwise(
      root, env,
      " train --task maze2d-umaze --method af-guide --planner-updates 6 --seed 3 --steps 3000"
      " --eval-every 250 --checkpoint-every 250 --eval-episodes 2 --batch-size 32"
      " --progress never --run-dir ");
  EXPECT_TRUE(fs::exists(root / "killed" / "trajectories.csv"));
  fs::remove_all(root);
}

TEST(CliTest, DatasetMakeThenValidateAndInfo) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("afb_cli_make_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string file = (dir / "maze.hdf5").string();
  Result r = RunCli("dataset make --task maze2d-large --size 3000 --num-envs 4 --out " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("3000 transitions"), std::string::npos) << r.out;
  r = RunCli("dataset validate " + file);  // the task is recorded in the file
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("task: maze2d-large"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("max abs error 0"), std::string::npos) << r.out;
  r = RunCli("dataset info " + file);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("afbench/recipe = D4RL maze2d recipe"), std::string::npos) << r.out;
  // An existing file is not overwritten without --force; a locomotion dataset needs its
  // behaviour policy, and a folder without one is named in one line.
  r = RunCli("dataset make --task maze2d-large --size 3000 --out " + file);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("--force"), std::string::npos) << r.out;
  fs::create_directories(dir / "no-policies");
  r = RunCli("dataset make --task hopper-medium --behavior-dir " + (dir / "no-policies").string() +
             " --out " + (dir / "h.hdf5").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("no such behavior policy"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir / "h.hdf5"));
  fs::remove_all(dir);
}

TEST(CliTest, TrainRejectsBadArguments) {
  Result r = RunCli("train --env hopper --steps 0 --run-dir /tmp/afb_never");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("--steps"), std::string::npos) << r.out;
  r = RunCli("train --env pendulum");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("halfcheetah"), std::string::npos) << r.out;  // lists the known envs
  r = RunCli("train --env hopper --method ppo");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("af-guide-sac"), std::string::npos) << r.out;
}

// The --tt-* flags: one line naming the flag, exit 1, before anything is loaded or written.
TEST(CliTest, TrainRejectsBadTtSearchFlags) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--method af-guide-tt --tt-beam 0", "--tt-beam must be 1 or more (got 0)"},
      {"--method af-guide-tt --tt-context -3", "--tt-context must be 0 or more, or -1"},
      {"--method af-guide-tt --preset smoke --tt-horizon 1",
       "--tt-replan-every (2) must be at most --tt-horizon (1)"},
      {"--method af-guide --tt-top-k 5",
       "--tt-top-k sets AF-Guide[TT]'s beam search; method AF-Guide has none"},
  };
  for (const auto& [args, expect] : cases) {
    const Result r = RunCli("train --task maze2d-umaze --run-dir /tmp/afb_never_tt " + args);
    EXPECT_EQ(r.code, 1) << args << "\n" << r.out;
    EXPECT_NE(r.out.find(expect), std::string::npos) << args << "\n" << r.out;
    EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << "expected exactly one line:\n" << r.out;
  }
  const Result r = RunCli("train --task maze2d-umaze --method af-guide-tt --tt-beam wide");
  EXPECT_NE(r.code, 0) << r.out;
  EXPECT_LT(r.code, 128) << r.out;
  EXPECT_NE(r.out.find("--tt-beam"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists("/tmp/afb_never_tt"));
  const Result help = RunCli("train --help");
  for (const char* flag : {"--tt-beam", "--tt-expansion", "--tt-horizon", "--tt-context",
                           "--tt-replan-every", "--tt-top-k"})
    EXPECT_NE(help.out.find(flag), std::string::npos) << flag << "\n" << help.out;
}

// The error contract: every nonsense flag is one line `afbench: error: ...` naming the flag,
// exit 1, before anything is written; no source paths, no assertion text.
TEST(CliTest, NonsenseFlagsAreOneLineNamingTheFlag) {
  namespace fs = std::filesystem;
  const std::string dir = "/tmp/afb_never_contract_" + std::to_string(::getpid());
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"run --task maze2d-umaze --methods '' --out " + dir, "--methods"},
      {"run --task maze2d-umaze --seeds '' --out " + dir, "--seeds"},
      {"run --task maze2d-umaze --steps 0 --out " + dir, "--steps"},
      {"run --task maze2d-umaze --jobs 0 --out " + dir, "--jobs"},
      {"dataset make --task maze2d-umaze --size -1 --out " + dir + "/d.hdf5", "--size"},
      {"dataset make --task maze2d-umaze --num-envs 0 --out " + dir + "/d.hdf5", "--num-envs"},
      {"train --env hopper --beta nan --method af-guide --run-dir " + dir, "--beta"},
      {"train --env hopper --beta inf --method af-guide --run-dir " + dir, "--beta"},
      {"train --env hopper --steps -5 --run-dir " + dir, "--steps"},
      {"train --env hopper --steps 99999999999999999999 --run-dir " + dir, "--steps"},
      {"train --env hopper --batch-size 100000 --buffer-size 10 --run-dir " + dir, "--batch-size"},
      {"train --env hopper --steps 9000000000 --run-dir " + dir, "--steps"},
      {"train --env hopper --threads 0 --run-dir " + dir, "--threads"},
      {"pretrain --task maze2d-umaze --updates 0", "--updates"},
      {"list --no-such-flag", "no-such-flag"},
      {"train --env hopper --steps ten --run-dir " + dir, "--steps"},
  };
  for (const auto& [args, flag] : cases) {
    const Result r = RunCli(args);
    EXPECT_EQ(r.code, 1) << args << "\n" << r.out;
    EXPECT_EQ(r.out.rfind("afbench: error: ", 0), 0u) << args << "\n" << r.out;
    EXPECT_NE(r.out.find(flag), std::string::npos) << args << "\n" << r.out;
    EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << "expected exactly one line:\n" << r.out;
    for (const char* dev : {"check failed", ".cc:", "issue "})
      EXPECT_EQ(r.out.find(dev), std::string::npos) << dev << " in: " << r.out;
  }
  EXPECT_FALSE(fs::exists(dir)) << "a refused command wrote " << dir;
  // --help and --version are not errors
  EXPECT_EQ(RunCli("train --help").code, 0);
  EXPECT_EQ(RunCli("--version").code, 0);
}

}  // namespace

// planner trace: a planner's targets along a dataset episode and a random walk from the start.
TEST(CliTest, PlannerTraceWritesPathsTargetsAndMeanDistances) {
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / ("afb_cli_trace_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const std::string bin = "env AFBENCH_DATA=" + (root / "data").string() +
                          " D4RL_DATASET_DIR=" + (root / "data").string() +
                          " AFBENCH_CACHE=" + (root / "cache").string() + " " +
                          std::string(AFB_BINARY);
  const std::string trace = bin + " planner trace --task maze2d-umaze --updates 6 --steps 40";
  Result r = afb::testing_util::RunCommand(
      bin + " dataset make --task maze2d-umaze --size 3000 --num-envs 4");
  ASSERT_EQ(r.code, 0) << r.out;
  // no planner yet: one line naming the command that makes it
  r = afb::testing_util::RunCommand(trace + " --out " + (root / "t").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(afb::testing_util::OneLine(r.out)) << r.out;
  EXPECT_NE(r.out.find("afbench pretrain --task maze2d-umaze --planner afdt --updates 6"),
            std::string::npos)
      << r.out;
  r = afb::testing_util::RunCommand(
      bin + " pretrain --task maze2d-umaze --planner afdt --updates 6 --progress never");
  ASSERT_EQ(r.code, 0) << r.out;
  r = afb::testing_util::RunCommand(trace + " --label small --out " + (root / "t").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("small: dataset (afdt checkpoint"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("small: random walk (afdt checkpoint"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("40 steps"), std::string::npos) << r.out;
  // the CSV: trajectories.csv's columns, 41 states per path, targets on all but the last
  std::ifstream csv(root / "t" / "planner-trace.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "method,episode,step,x,y,goal_x,goal_y");
  int rows = 0, with_target = 0;
  while (std::getline(csv, line)) {
    ++rows;
    if (line.back() != ',') ++with_target;
  }
  EXPECT_EQ(rows, 2 * 41);
  EXPECT_EQ(with_target, 2 * 40);
  std::ifstream svg(root / "t" / "planner-trace.svg");
  const std::string text((std::istreambuf_iterator<char>(svg)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("small: random walk"), std::string::npos);
  EXPECT_NE(text.find("dots: targets s̃(t+1)"), std::string::npos);
  EXPECT_EQ(text.find("(seed "), std::string::npos);
  // a task without a maze, and labels that do not match the datasets
  r = afb::testing_util::RunCommand(bin + " planner trace --task hopper-medium --out " +
                                    (root / "u").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(afb::testing_util::OneLine(r.out)) << r.out;
  EXPECT_NE(r.out.find("not a maze task (--task)"), std::string::npos) << r.out;
  r = afb::testing_util::RunCommand(trace + " --label a --label b --out " + (root / "u").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("(--label)"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(root / "u"));
  fs::remove_all(root);
}
