// Runs the afbench binary as a user would and checks output and exit codes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include "core/atomic_file.h"
#include "core/file_lock.h"
#include "core/provenance.h"
#include "reports/metric_sink.h"
#include "reports/run_folders.h"
#include "tests/run_command.h"

namespace {

using Result = afb::testing_util::CommandResult;

Result RunCli(const std::string& args) {
  return afb::testing_util::RunCommand(std::string(AFB_BINARY) + " " + args);
}

// The environment that gives a command its own data folder and cache under `root`
// ("env AFBENCH_DATA=... ", to put before the binary).
std::string PrivateDataEnv(const std::filesystem::path& root) {
  const std::string data = (root / "data").string();
  return "env AFBENCH_DATA=" + data + " D4RL_DATASET_DIR=" + data +
         " AFBENCH_CACHE=" + (root / "cache").string() + " ";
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

// `afbench report`'s bad input: each one line naming the folder or the flag, exit code 1.
TEST(CliTest, ReportBadInputIsOneLineNamingIt) {
  const std::string empty = ::testing::TempDir() + "afb_report_empty";
  std::filesystem::create_directories(empty);
  for (const auto& [args, what] : std::vector<std::pair<std::string, std::string>>{
           {"report /no/such/folder", "no such run folder: /no/such/folder"},
           {"report " + empty, "no run folders (folders with a progress.csv) below " + empty},
           {"report " + empty + " --last-k 0", "--last-k: Value 0 not in range 1 to 1000"}}) {
    const Result r = RunCli(args);
    EXPECT_EQ(r.code, 1) << args << "\n" << r.out;
    EXPECT_EQ(r.out.rfind("afbench: error: ", 0), 0u) << args << "\n" << r.out;
    EXPECT_NE(r.out.find(what), std::string::npos) << args << "\n" << r.out;
    EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << "expected exactly one line:\n" << r.out;
  }
  std::filesystem::remove_all(empty);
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
  const std::string env = PrivateDataEnv(root);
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

// Two pretrainings of one planner do not train it twice at once: the second waits for the
// first's lock (held here by the test, as if by another afbench), then finds the planner cached.
TEST(CliTest, PretrainOfAPlannerInTrainingWaitsForItThenUsesIt) {
  namespace fs = std::filesystem;
  const fs::path root =
      fs::temp_directory_path() / ("afb_cli_pretrain_lock_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const std::string bin = PrivateDataEnv(root) + std::string(AFB_BINARY);
  Result r = afb::testing_util::RunCommand(
      bin + " dataset make --task maze2d-umaze --size 3000 --num-envs 4");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string pretrain =
      bin + " pretrain --task maze2d-umaze --planner afdt --updates 6 --progress never";
  const std::string first_record = (root / "first.json").string();
  r = afb::testing_util::RunCommand(pretrain + " --record " + first_record);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string kWritten = "planner written to ";
  const size_t at = r.out.find(kWritten);
  ASSERT_NE(at, std::string::npos) << r.out;
  const std::string planner =
      r.out.substr(at + kWritten.size(), r.out.find('\n', at) - at - kWritten.size());
  ASSERT_TRUE(fs::exists(planner)) << planner;
  // --record: what the call did, for a parent to read
  const nlohmann::json first = nlohmann::json::parse(afb::ReadFile(first_record));
  EXPECT_EQ(first["planner_file"], planner) << first.dump(2);
  EXPECT_EQ(first["cached"], false) << first.dump(2);
  EXPECT_EQ(first["updates"], 6) << first.dump(2);
  EXPECT_EQ(first["resumed_from_update"], 0) << first.dump(2);
  EXPECT_GT(first["seconds"].get<double>(), 0) << first.dump(2);

  auto lock = std::make_unique<afb::FileLock>(planner + ".lock", afb::FileLock::Mode::kTry);
  ASSERT_TRUE(lock->held());
  const std::string out = (root / "second.txt").string();
  const std::string background = "(" + pretrain + " --record " + (root / "second.json").string() +
                                 " > " + out + " 2>&1; echo exit $? >> " + out + ") &";
  ASSERT_EQ(std::system(background.c_str()), 0);
  auto read = [&] {
    std::ifstream in(out);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  const std::string waiting =
      "waiting for another afbench process (pid " + std::to_string(::getpid()) + ")";
  for (int i = 0; i < 300 && read().find(waiting) == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_NE(read().find(waiting), std::string::npos) << read();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(read().find("exit"), std::string::npos) << read();  // still waiting
  lock.reset();
  for (int i = 0; i < 300 && read().find("exit") == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const std::string second = read();
  EXPECT_NE(second.find("exit 0"), std::string::npos) << second;
  EXPECT_NE(second.find("afdt planner already cached"), std::string::npos) << second;
  const nlohmann::json cached =
      nlohmann::json::parse(afb::ReadFile((root / "second.json").string()));
  EXPECT_EQ(cached["cached"], true) << cached.dump(2);
  EXPECT_EQ(cached["planner_file"], planner) << cached.dump(2);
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
      {"--method af-guide-tt --tt-beam 0",
       "afbench: error: beam width 0 is out of range: 1 or more (--tt-beam)"},
      {"--method af-guide-tt --tt-context -3",
       "context -3 is out of range: 0 or more, or -1 for as many past transitions as the "
       "planner's window allows (--tt-context)"},
      {"--method af-guide-tt --preset smoke --tt-horizon 1",
       "replan every 2 is out of range: 1 to the horizon, 1, since"},
      // the model train would pretrain (10 transitions, 100 bins): known at parse time
      {"--method af-guide-tt --tt-horizon 10 --tt-replan-every 1",
       "afbench: error: horizon 10 does not fit the maze2d-umaze tt planner's model's window of "
       "10 transitions (horizon + 1): 1 to 9 (--tt-horizon)"},
      {"--method af-guide-tt --tt-context 5 --tt-horizon 5",
       "context 5 + horizon 5 + 1 = 11 transitions do not fit the maze2d-umaze tt planner's "
       "model's window of 10: context + horizon at most 9, or context -1 for what the window "
       "allows (--tt-context, --tt-horizon)"},
      {"--method af-guide-tt --tt-top-k 101",
       "afbench: error: top-k 101 is out of range: 1 to the maze2d-umaze tt planner's model's "
       "100 bins per token (--tt-top-k)"},
      {"--method af-guide-tt --tt-weight-bits 8",
       "weight bits 8 is out of range: 32 (fp32) or 16 (fp16) (--tt-weight-bits)"},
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
// The planner commands' scratch: data and cache folders under `root` with a small
// maze2d-umaze dataset; `bin` runs afbench on them. `command` (a planner command that needs the
// 6-update afdt planner) first fails in one line naming the pretrain command that makes it,
// which is then run.
struct PlannerScratch {
  std::filesystem::path root;
  std::string bin;
};
void MakePlannerScratch(const std::string& name, const std::string& command,
                        PlannerScratch* scratch) {
  namespace fs = std::filesystem;
  scratch->root =
      fs::temp_directory_path() / ("afb_cli_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(scratch->root);
  scratch->bin = PrivateDataEnv(scratch->root) + std::string(AFB_BINARY);
  Result r = afb::testing_util::RunCommand(
      scratch->bin + " dataset make --task maze2d-umaze --size 3000 --num-envs 4");
  ASSERT_EQ(r.code, 0) << r.out;
  r = afb::testing_util::RunCommand(scratch->bin + command);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(afb::testing_util::OneLine(r.out)) << r.out;
  EXPECT_NE(r.out.find("afbench pretrain --task maze2d-umaze --planner afdt --updates 6"),
            std::string::npos)
      << r.out;
  r = afb::testing_util::RunCommand(
      scratch->bin + " pretrain --task maze2d-umaze --planner afdt --updates 6 --progress never");
  ASSERT_EQ(r.code, 0) << r.out;
}

TEST(CliTest, PlannerTraceWritesPathsTargetsAndMeanDistances) {
  namespace fs = std::filesystem;
  PlannerScratch scratch;
  const std::string trace_args = " planner trace --task maze2d-umaze --updates 6 --steps 40";
  const fs::path refused =
      fs::temp_directory_path() / ("afb_cli_trace_refused_" + std::to_string(::getpid()));
  ASSERT_NO_FATAL_FAILURE(
      MakePlannerScratch("trace", trace_args + " --out " + refused.string(), &scratch));
  EXPECT_FALSE(fs::exists(refused));
  const fs::path& root = scratch.root;
  const std::string trace = scratch.bin + trace_args;
  Result r;
  // a label with a comma: the CSV quotes it
  r = afb::testing_util::RunCommand(trace + " --label 'small, \"quoted\"' --out " +
                                    (root / "t").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("small, \"quoted\": dataset (afdt checkpoint"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("small, \"quoted\": random walk (afdt checkpoint"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("40 steps"), std::string::npos) << r.out;
  // the CSV: trajectories.csv's columns, 41 states per path, targets on all but the last
  std::ifstream csv(root / "t" / "planner-trace.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "method,episode,step,x,y,goal_x,goal_y");
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("\"small, \"\"quoted\"\": dataset\",0,0,", 0), 0u) << line;
  const std::vector<afb::reports::TrajectoryPoint> points =
      afb::reports::ReadTrajectories((root / "t" / "planner-trace.csv").string());
  ASSERT_EQ(points.size(), 2u * 41);
  EXPECT_EQ(points.front().method, "small, \"quoted\": dataset");
  EXPECT_EQ(points.back().method, "small, \"quoted\": random walk");
  int with_target = 0;
  for (const afb::reports::TrajectoryPoint& p : points) with_target += std::isfinite(p.goal_x);
  EXPECT_EQ(with_target, 2 * 40);
  std::ifstream svg(root / "t" / "planner-trace.svg");
  const std::string text((std::istreambuf_iterator<char>(svg)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find(": random walk"), std::string::npos);
  EXPECT_NE(text.find("dots: targets s̃(t+1)"), std::string::npos);
  EXPECT_EQ(text.find("(seed "), std::string::npos);
  // a task without a maze, and labels that do not match the datasets
  r = afb::testing_util::RunCommand(scratch.bin + " planner trace --task hopper-medium --out " +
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

TEST(CliTest, PlannerEvalScoresTheHeldOutTrajectories) {
  namespace fs = std::filesystem;
  PlannerScratch scratch;
  const std::string eval_args = " planner eval --task maze2d-umaze --updates 6";
  ASSERT_NO_FATAL_FAILURE(MakePlannerScratch("peval", eval_args, &scratch));
  const fs::path& root = scratch.root;
  const std::string eval = scratch.bin + eval_args;
  Result r;
  const fs::path out = root / "e" / "eval.json";
  r = afb::testing_util::RunCommand(eval + " --max-steps 30 --envs 3 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("afdt checkpoint 6 on maze2d-umaze:"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(afb::ReadFile(out.string()));
  EXPECT_EQ(j["planner"], "afdt");
  EXPECT_EQ(j["commit"], afb::SourceCommit());  // what made the numbers
  EXPECT_EQ(j["checkpoint_update"], 6);
  const int n = j["trajectories"].get<int>();
  ASSERT_GE(n, 1);
  EXPECT_EQ(j["held_out_trajectories"].get<int>(), n);
  EXPECT_EQ(j["per_trajectory"].size(), static_cast<size_t>(n));
  int64_t steps = 0;
  for (const auto& t : j["per_trajectory"]) {
    EXPECT_LE(t["steps"].get<int64_t>(), 30);
    steps += t["steps"].get<int64_t>();
  }
  EXPECT_EQ(j["planned_steps"].get<int64_t>(), steps);
  EXPECT_GT(j["error_all"].get<double>(), 0.0);
  // the same numbers one trajectory at a time
  r = afb::testing_util::RunCommand(eval + " --max-steps 30 --envs 1 --out " +
                                    (root / "e" / "one.json").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json one =
      nlohmann::json::parse(afb::ReadFile((root / "e" / "one.json").string()));
  int planned = 0;  // a single-step trajectory has nothing to plan: null
  for (int k = 0; k < n; ++k) {
    const auto &a = one["per_trajectory"][k]["mean_error"],
               &b = j["per_trajectory"][k]["mean_error"];
    ASSERT_EQ(a.is_null(), b.is_null()) << k;
    if (a.is_null()) continue;
    ++planned;
    EXPECT_NEAR(a.get<double>(), b.get<double>(), 1e-4) << k;
  }
  EXPECT_GE(planned, 1);
  // search flags on a planner without a search
  r = afb::testing_util::RunCommand(eval + " --tt-beam 4");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(afb::testing_util::OneLine(r.out)) << r.out;
  EXPECT_NE(r.out.find("--tt-beam sets the tt planner's search"), std::string::npos) << r.out;
  // another return-to-go target: named in the setting, other numbers
  r = afb::testing_util::RunCommand(eval + " --max-steps 30 --envs 3 --rtg-target 7 --out " +
                                    (root / "e" / "rtg.json").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json rtg =
      nlohmann::json::parse(afb::ReadFile((root / "e" / "rtg.json").string()));
  EXPECT_EQ(rtg["setting"], "afdt (return-to-go target 7)") << rtg["setting"];
  EXPECT_NE(rtg["error_all"].get<double>(), j["error_all"].get<double>());
  // ... which AF-Imitation has no input for
  r = afb::testing_util::RunCommand(scratch.bin +
                                    " planner eval --task maze2d-umaze --updates 6 --planner imi "
                                    "--rtg-target 7");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(afb::testing_util::OneLine(r.out)) << r.out;
  EXPECT_NE(r.out.find("--rtg-target is the afdt planner's return input"), std::string::npos)
      << r.out;
  fs::remove_all(root);
}
