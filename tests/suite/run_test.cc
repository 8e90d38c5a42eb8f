// `afbench run` end to end as a user runs it: flags, the smoke preset on maze2d-umaze, finished
// folders kept, resume after the whole run was killed.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "core/atomic_file.h"
#include "reports/metric_sink.h"
#include "tests/run_command.h"
#include "tests/suite/run_sandbox.h"

namespace {

namespace fs = std::filesystem;
using Result = afb::testing_util::CommandResult;
using afb::testing_util::Sandbox;

using afb::testing_util::OneLine;

TEST(RunCommandTest, BadFlagsAreOneLineAndNonZero) {
  const Sandbox box("flags");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"run --task hopper-random", "unknown task 'hopper-random'"},
      {"run --task maze2d-umaze --methods sac,ppo", "unknown method 'ppo'"},
      {"run --task maze2d-umaze --methods sac,sac", "listed twice"},
      {"run --task maze2d-umaze --preset huge", "unknown preset 'huge'"},
      {"run --task maze2d-umaze --seeds 3-1", "bad --seeds '3-1'"},
      {"run --task maze2d-umaze --seeds 0,x", "bad --seeds '0,x'"},
      {"run --task maze2d-umaze --seeds 0,1,0", "seed 0 twice"},
      {"run --task maze2d-umaze --seeds ''", "--seeds: an empty list"},
      {"run --task maze2d-umaze --resume --force", "contradict"},
      {"run --task maze2d-umaze --progress sometimes", "--progress"},
      {"run --task maze2d-umaze --methods af-guide-tt --tt-beam 0",
       "beam width 0 is out of range: 1 or more (--tt-beam)"},
      {"run --task maze2d-umaze --methods all --tt-replan-every 3",
       "replan every 3 is out of range: 1 to the horizon, 2, since"},
      {"run --task maze2d-umaze --methods af-guide-tt --tt-top-k 500",
       "top-k 500 is out of range: 1 to the maze2d-umaze tt planner's model's 100 bins per token "
       "(--tt-top-k)"},
      {"run --task maze2d-umaze --methods af-guide-tt --tt-horizon 12 --tt-replan-every 1",
       "context 2 + horizon 12 + 1 = 15 transitions do not fit the maze2d-umaze tt planner's "
       "model's window of 10: context + horizon at most 9, or context -1 for what the window "
       "allows (--tt-context, --tt-horizon)"},
      {"run --task maze2d-umaze --tt-horizon 3", "af-guide-tt is not among the methods"},
  };
  for (const auto& [args, expect] : cases) {
    // (--steps keeps it short should a case ever be accepted by mistake)
    const Result r = box.Cli(args + " --steps 100 --out " + box.Out());
    EXPECT_EQ(r.code, 1) << args << "\n" << r.out;
    EXPECT_NE(r.out.find(expect), std::string::npos) << args << "\n" << r.out;
    EXPECT_TRUE(OneLine(r.out)) << args << ": expected exactly one line:\n" << r.out;
  }
  EXPECT_FALSE(fs::exists(box.Out())) << "a rejected command must not create run folders";
}

TEST(RunCommandTest, ListShowsThePresetTable) {
  const Sandbox box("list");
  const Result r = box.Cli("list");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("Presets"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  quick       100000   100000   200000"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  paper      1000000  1000000  1000000      10000       10"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  quick   AF-Guide[TT] search (--tt-*): beam 4 x 1, horizon 2, context "
                       "2, replan every 2, top-k 10, fp16 weights\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  paper   AF-Guide[TT] search (--tt-*): beam 32 x 2, horizon 5, context "
                       "max, replan every 1, top-k 10\n"),
            std::string::npos)
      << r.out;
}

// Smoke preset on maze2d-umaze with every AFDT-family method: dataset found, planners
// pretrained, cells run, report written with the fixed metric names; a second call keeps the
// finished folders.
TEST(RunCommandTest, SmokeRunEndToEndOnMaze2d) {
  const Sandbox box("smoke");
  Result r = box.Cli("dataset make --task maze2d-umaze --size 20000 --num-envs 4");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string cmd =
      "run --task maze2d-umaze --preset smoke --steps 1000 --seeds 0 "
      "--methods af-guide-imi,sac,af-guide,af-guide-sac --progress never "
      "--out " +
      box.Out();
  r = box.Cli(cmd);
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* s : {"preset smoke", "planner afdt", "planner imi", "finished SAC seed 0",
                        "finished AF-Guide[Imi] seed 0", "AF-Guide[SAC]", "report:"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
  const fs::path task = fs::path(box.Out()) / "maze2d-umaze";
  for (const char* f : {"report/summary.md", "report/timing.md", "report/curves-maze2d-umaze.svg",
                        "report/trajectories-maze2d-umaze.svg", "pretrain-afdt.json",
                        "pretrain-imi.json", "af-guide/seed-0/pretrain.json"})
    EXPECT_TRUE(fs::exists(task / f)) << f;

  // Fixed metric names, preset and commit in config.json.
  std::set<std::string> names;
  for (const auto& row :
       afb::reports::ReadMetrics((task / "af-guide/seed-0/progress.csv").string()))
    names.insert(row.metric);
  for (const char* m :
       {"eval/return", "eval/normalized_score", "eval/success_rate", "train/critic_loss",
        "train/guide_reward", "time/env_steps_per_s", "time/update_ms", "time/planner_us"})
    EXPECT_TRUE(names.count(m)) << m;
  const std::string config = afb::ReadFile((task / "sac/seed-0/config.json").string());
  EXPECT_NE(config.find("\"preset\": \"smoke\""), std::string::npos) << config;
  EXPECT_NE(config.find("\"commit\""), std::string::npos) << config;

  const std::string md = afb::ReadFile((task / "report/summary.md").string());
  for (const char* s : {"| SAC | 1 (0) | 1000 |", "| AF-Guide[Imi] | 1 (0) | 1000 |",
                        "AF-Guide vs AF-Guide[SAC]", "AF-Guide vs AF-Guide[Imi]", "preset smoke"})
    EXPECT_NE(md.find(s), std::string::npos) << s << "\n" << md;
  const std::string timing = afb::ReadFile((task / "report/timing.md").string());
  EXPECT_NE(timing.find("afdt 200 updates"), std::string::npos) << timing;

  // Again: nothing is rerun or overwritten, the planners come from the cache.
  const auto before = fs::last_write_time(task / "sac/seed-0/progress.csv");
  r = box.Cli(cmd);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("4 run(s) already finished"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("started"), std::string::npos) << r.out;
  EXPECT_EQ(fs::last_write_time(task / "sac/seed-0/progress.csv"), before);
  // A different budget in the same folders is refused.
  r = box.Cli(
      "run --task maze2d-umaze --preset smoke --steps 1500 --seeds 0 --methods sac "
      "--progress never --out " +
      box.Out());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("total_steps 1000 (this run: 1500)"), std::string::npos) << r.out;
}

// Kill the whole `run` (SIGKILL: its children die with it) mid-way, then --resume: the metrics
// equal those of a run that was never interrupted.
TEST(RunCommandTest, ResumeAfterKillingTheRunGivesTheSameMetrics) {
  const Sandbox box("resume");
  const std::string common =
      " run --task maze2d-umaze --methods sac --seeds 0 --preset smoke "
      "--steps 4000 --progress never --out ";
  const std::string clean = (box.root / "clean").string(), killed = (box.root / "killed").string();
  Result r = box.Cli(common + clean);
  ASSERT_EQ(r.code, 0) << r.out;

  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string args =
        box.Env() + "exec " + AFB_BINARY + common + killed + " >/dev/null 2>&1";
    execl("/bin/sh", "sh", "-c", args.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  const std::string latest = killed + "/maze2d-umaze/sac/seed-0/checkpoint/LATEST";
  for (int i = 0; i < 120000; ++i) {
    if (fs::exists(latest)) {
      const std::string at = afb::ReadFile(latest);
      if (!at.empty() && std::stoll(at) >= 1000) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run finished before it could be killed";
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the child follows its parent
  EXPECT_LT(std::stoll(afb::ReadFile(latest)), 4000);

  // Without --resume the unfinished folder is refused, with it the run completes.
  r = box.Cli(common + killed);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("--resume"), std::string::npos) << r.out;
  EXPECT_TRUE(OneLine(r.out)) << r.out;
  r = box.Cli(common + killed + " --resume");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("resuming at step"), std::string::npos) << r.out;
  auto values = [](const std::string& out) {
    std::vector<std::tuple<int64_t, std::string, double>> v;
    for (const auto& row : afb::reports::ReadMetrics(out + "/maze2d-umaze/sac/seed-0/progress.csv"))
      if (row.metric.rfind("time/", 0) != 0) v.emplace_back(row.env_step, row.metric, row.value);
    return v;
  };
  const auto a = values(clean), b = values(killed);
  EXPECT_GT(a.size(), 30u);
  EXPECT_EQ(a, b);
  EXPECT_TRUE(fs::exists(killed + "/maze2d-umaze/report/summary.md"));
}

}  // namespace
