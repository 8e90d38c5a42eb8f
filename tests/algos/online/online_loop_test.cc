#include "algos/online/online_loop.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "algos/nn/gemm.h"
#include "algos/online/methods.h"
#include "algos/online/run_folder.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/stop_signals.h"
#include "reports/metric_sink.h"

namespace afb::online {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  fs::path p =
      fs::temp_directory_path() / ("afb_online_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

// A small but complete run: random steps, updates, three evaluations, checkpoints.
OnlineConfig Small(const std::string& dir) {
  OnlineConfig c;
  c.task = EnvTask("hopper");  // scored with hopper's D4RL references
  c.seed = 5;
  c.total_steps = 600;
  c.learning_starts = 100;
  c.train_every = 5;
  c.eval_every = 200;
  c.eval_episodes = 2;
  c.checkpoint_every = 200;
  c.batch_size = 32;
  c.run_dir = dir;
  c.progress = ProgressBar::Mode::kNever;
  return c;
}

// Metric values without wall-clock columns (time/* and wall_s differ between runs).
std::vector<std::tuple<int64_t, std::string, double>> Values(const std::string& dir) {
  std::vector<std::tuple<int64_t, std::string, double>> v;
  for (const auto& r : reports::ReadMetrics(dir + "/progress.csv"))
    if (r.metric.rfind("time/", 0) != 0) v.emplace_back(r.env_step, r.metric, r.value);
  return v;
}

// The message of the afb::Error RunOnline(c) throws, or "no error".
std::string RunError(const OnlineConfig& c) {
  try {
    RunOnline(c);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(OnlineLoopTest, SmokeRunWritesMetricsConfigAndCheckpoint) {
  const std::string dir = TempDir("smoke");
  const OnlineResult r = RunOnline(Small(dir));
  EXPECT_EQ(r.env_steps, 600);
  EXPECT_FALSE(r.resumed);
  const auto rows = reports::ReadMetrics(dir + "/progress.csv");
  int evals = 0;
  for (const auto& row : rows) {
    EXPECT_TRUE(std::isfinite(row.value)) << row.metric;
    EXPECT_EQ(row.method, "SAC");
    if (row.metric == kEvalReturn) ++evals;
  }
  EXPECT_EQ(evals, 3);
  EXPECT_TRUE(fs::exists(dir + "/config.json"));
  EXPECT_TRUE(fs::exists(dir + "/checkpoint/LATEST"));
  EXPECT_EQ(ReadFile(dir + "/checkpoint/LATEST"), "600");
  // The two newest checkpoint generations are kept.
  EXPECT_TRUE(fs::exists(dir + "/checkpoint/agent-600.bin"));
  EXPECT_TRUE(fs::exists(dir + "/checkpoint/agent-400.bin"));
  EXPECT_FALSE(fs::exists(dir + "/checkpoint/agent-200.bin"));
  // A finished run is not redone.
  const OnlineResult again = RunOnline(Small(dir));
  EXPECT_TRUE(again.already_finished);
  fs::remove_all(dir);
}

// A committed run folder keeps config.json, progress.csv and events.log but no checkpoints: its
// finish line says it is finished, and nothing in it is rewritten. A folder whose checkpoints
// are gone partway is refused rather than started over: its rows would be replaced.
TEST(OnlineLoopTest, AFolderKeptWithoutCheckpointsIsFinishedOrRefusedNeverRestarted) {
  const std::string dir = TempDir("committed");
  RunOnline(Small(dir));
  fs::remove_all(dir + "/checkpoint");
  const std::string rows = ReadFile(dir + "/progress.csv"), events = ReadFile(dir + "/events.log");
  const OnlineResult again = RunOnline(Small(dir));
  EXPECT_TRUE(again.already_finished);
  EXPECT_EQ(again.env_steps, 600);
  EXPECT_EQ(ReadFile(dir + "/progress.csv"), rows);
  EXPECT_EQ(ReadFile(dir + "/events.log"), events);
  fs::remove_all(dir);

  const std::string part = TempDir("lost_checkpoints");
  OnlineConfig crash = Small(part);
  crash.on_step = [](int64_t step) {
    if (step == 500) throw std::runtime_error("simulated crash");
  };
  EXPECT_THROW(RunOnline(crash), std::runtime_error);
  fs::remove_all(part + "/checkpoint");
  const std::string part_rows = ReadFile(part + "/progress.csv");
  const std::string error = RunError(Small(part));
  EXPECT_NE(error.find("no checkpoint to resume from, though events.log records one at env step "
                       "400"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("--overwrite"), std::string::npos) << error;
  EXPECT_EQ(ReadFile(part + "/progress.csv"), part_rows);
  fs::remove_all(part);
}

TEST(OnlineLoopTest, ResumeAfterACrashGivesTheSameMetrics) {
  const std::string a = TempDir("uninterrupted"), b = TempDir("crashed");
  RunOnline(Small(a));
  OnlineConfig crash = Small(b);
  crash.on_step = [](int64_t step) {
    if (step == 500) throw std::runtime_error("simulated crash");
  };
  EXPECT_THROW(RunOnline(crash), std::runtime_error);
  EXPECT_EQ(ReadFile(b + "/checkpoint/LATEST"), "400");
  const OnlineResult r = RunOnline(Small(b));
  EXPECT_TRUE(r.resumed);
  EXPECT_EQ(Values(a), Values(b));
  // Each session names the machine it ran on: the start line and the resume line.
  const std::string events = ReadFile(b + "/events.log"), machine = MachineField() + "\n";
  EXPECT_EQ(machine.rfind(" machine=\"", 0), 0u) << machine;
  const size_t start = events.find("start "), resume = events.find("resume step=400 ");
  ASSERT_NE(start, std::string::npos) << events;
  ASSERT_NE(resume, std::string::npos) << events;
  EXPECT_NE(events.find(machine, start), std::string::npos) << events;
  EXPECT_EQ(events.substr(events.find('\n', resume) - machine.size() + 1, machine.size()), machine)
      << events;
  fs::remove_all(a);
  fs::remove_all(b);
}

// The matrix kernel is part of the run: a run started on Eigen resumes on Eigen whatever the
// build's default, and a folder from before the field existed counts as Eigen.
TEST(OnlineLoopTest, ResumeKeepsTheRunsMatrixKernel) {
  const std::string a = TempDir("eigen_whole"), b = TempDir("eigen_resumed");
  const nn::GemmBackend before = nn::CurrentGemmBackend();
  OnlineConfig whole = Small(a);
  whole.gemm = "eigen";
  RunOnline(whole);
  EXPECT_NE(ReadFile(a + "/config.json").find("\"gemm\": \"eigen\""), std::string::npos);
  OnlineConfig crash = Small(b);
  crash.gemm = "eigen";
  crash.on_step = [](int64_t step) {
    if (step == 500) throw std::runtime_error("simulated crash");
  };
  EXPECT_THROW(RunOnline(crash), std::runtime_error);
  // Drop the field, as in folders written before it existed; resume without asking for Eigen.
  std::string cfg = ReadFile(b + "/config.json");
  const size_t at = cfg.find("  \"gemm\": \"eigen\",\n");
  ASSERT_NE(at, std::string::npos) << cfg;
  cfg.erase(at, std::string("  \"gemm\": \"eigen\",\n").size());
  WriteFileAtomic(b + "/config.json", cfg);
  const OnlineConfig resume = Small(b);  // gemm empty: the build's default for new runs
  EXPECT_EQ(resume.RunGemm(), "eigen");
  EXPECT_TRUE(RunOnline(resume).resumed);
  EXPECT_EQ(Values(a), Values(b));
  EXPECT_EQ(nn::CurrentGemmBackend(), before) << "the run's kernel is restored afterwards";
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(OnlineLoopTest, OneAndTwoThreadsGiveTheSameMetrics) {
  const std::string a = TempDir("t1"), b = TempDir("t2");
  OnlineConfig c1 = Small(a);
  c1.total_steps = 400;
  OnlineConfig c2 = Small(b);
  c2.total_steps = 400;
  c2.threads = 2;
  RunOnline(c1);
  RunOnline(c2);
  EXPECT_EQ(Values(a), Values(b));
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(OnlineLoopTest, DifferentConfigInTheRunFolderIsAnError) {
  const std::string dir = TempDir("conflict");
  OnlineConfig c = Small(dir);
  c.total_steps = 200;
  RunOnline(c);
  c.seed = 6;
  const std::string error = RunError(c);
  EXPECT_NE(error.find("different config"), std::string::npos) << error;
  c.overwrite = true;
  EXPECT_FALSE(RunOnline(c).resumed);
  fs::remove_all(dir);
}

// A finished run extended to more steps gives the numbers of one run of the longer length.
TEST(OnlineLoopTest, ExtendingAFinishedRunEqualsTheLongerRun) {
  const std::string a = TempDir("long"), b = TempDir("extended");
  OnlineConfig whole = Small(a);
  whole.buffer_size = 600;
  RunOnline(whole);
  OnlineConfig shorter = Small(b);
  shorter.buffer_size = 600;
  shorter.total_steps = 400;
  EXPECT_EQ(RunOnline(shorter).env_steps, 400);
  OnlineConfig longer = Small(b);
  longer.buffer_size = 600;
  const std::string error = RunError(longer);  // a longer --steps alone is refused, naming the flag
  EXPECT_NE(error.find("holds a run of 400 env steps; pass --extend"), std::string::npos) << error;
  longer.extend = true;
  const OnlineResult r = RunOnline(longer);
  EXPECT_TRUE(r.resumed);
  EXPECT_EQ(r.env_steps, 600);
  EXPECT_EQ(Values(a), Values(b));
  EXPECT_NE(ReadFile(b + "/config.json").find("\"total_steps\": 600"), std::string::npos);
  EXPECT_NE(ReadFile(b + "/events.log").find("extend total_steps=400->600"), std::string::npos);
  // Shorter is still a mismatch, extend or not.
  OnlineConfig back = Small(b);
  back.buffer_size = 600;
  back.total_steps = 400;
  back.extend = true;
  const std::string shorter_error = RunError(back);
  EXPECT_NE(shorter_error.find("different config"), std::string::npos) << shorter_error;
  fs::remove_all(a);
  fs::remove_all(b);
}

// A run whose replay capacity is its length cannot keep its numbers when made longer.
TEST(OnlineLoopTest, ExtendingARunSizedByItsStepsIsOneClearError) {
  const std::string dir = TempDir("extend_capacity");
  OnlineConfig c = Small(dir);
  c.total_steps = 200;
  RunOnline(c);
  c.total_steps = 400;
  c.extend = true;
  const std::string error = RunError(c);
  EXPECT_NE(error.find("cannot be extended"), std::string::npos) << error;
  fs::remove_all(dir);
}

// A run folder of the older config.json shape (format 1: no "format" key, capsule_inertia,
// target_entropy and init recorded only when not the default) is read as the same run; a format
// this build does not know is refused in one line naming the file.
TEST(OnlineLoopTest, OlderConfigFormatIsTheSameRunAndANewerOneIsRefused) {
  const std::string dir = TempDir("config_format");
  RunOnline(Small(dir));
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(ReadFile(dir + "/config.json"));
  EXPECT_EQ(j["format"], kRunConfigFormat);
  for (const char* k : {"format", "capsule_inertia", "target_entropy", "init"}) j.erase(k);
  WriteFileAtomic(dir + "/config.json", j.dump(2) + "\n");
  EXPECT_TRUE(RunOnline(Small(dir)).already_finished);
  OnlineConfig longer = Small(dir);
  longer.total_steps = 800;
  // the same run but for its steps: a longer one would extend it (here its capacity forbids it)
  EXPECT_NE(RunError(longer).find("its replay capacity is its --steps (600"), std::string::npos)
      << RunError(longer);
  j["format"] = kRunConfigFormat + 1;
  WriteFileAtomic(dir + "/config.json", j.dump(2) + "\n");
  const std::string error = RunError(Small(dir));
  EXPECT_NE(error.find("config.json: config format 3 is not one this afbench"), std::string::npos)
      << error;
  fs::remove_all(dir);
}

// --target-entropy reaches the agent (alpha follows it), is recorded in config.json (null: SB3's
// -|A|), and a value the tuning cannot use is one clear error.
TEST(OnlineLoopTest, TargetEntropyIsRecordedAndUsed) {
  const std::string a = TempDir("entropy_default"), b = TempDir("entropy_set");
  RunOnline(Small(a));
  OnlineConfig set = Small(b);
  set.target_entropy = 5.0;  // hopper's default is -3; early logp is well above -5
  RunOnline(set);
  EXPECT_NE(ReadFile(a + "/config.json").find("\"target_entropy\": null"), std::string::npos);
  EXPECT_NE(ReadFile(b + "/config.json").find("\"target_entropy\": 5.0"), std::string::npos);
  auto last_alpha = [](const std::string& dir) {
    double alpha = 0;
    for (const auto& r : reports::ReadMetrics(dir + "/progress.csv"))
      if (r.metric == kTrainAlpha) alpha = r.value;
    return alpha;
  };
  // log_alpha's gradient is -(logp + target), and Adam moves it by about lr per update whatever
  // the gradient's size: alpha falls from 1 while logp + target < 0 (the default) and rises while
  // it is > 0 (target 5).
  EXPECT_LT(last_alpha(a), 1.0);
  EXPECT_GT(last_alpha(b), 1.0);
  // Resuming with another target is a config mismatch, not a silent change.
  OnlineConfig other = Small(b);
  other.target_entropy = -2.0;
  other.total_steps = 600;
  EXPECT_NE(RunError(other).find("different config"), std::string::npos) << RunError(other);
  for (double bad : {0.0, std::numeric_limits<double>::infinity()}) {
    OnlineConfig c = Small(TempDir("entropy_bad"));
    c.target_entropy = bad;
    EXPECT_NE(RunError(c).find("--target-entropy must be a finite, non-zero number"),
              std::string::npos)
        << RunError(c);
  }
  fs::remove_all(a);
  fs::remove_all(b);
}

// --init orthogonal reaches the agent (other numbers) and is recorded in config.json; the
// default, torch, is not recorded (run folders from before the flag are unchanged).
TEST(OnlineLoopTest, InitIsRecordedAndUsed) {
  const std::string a = TempDir("init_default"), b = TempDir("init_orth");
  RunOnline(Small(a));
  OnlineConfig orth = Small(b);
  orth.init = "orthogonal";
  RunOnline(orth);
  EXPECT_NE(ReadFile(a + "/config.json").find("\"init\": \"torch\""), std::string::npos);
  EXPECT_NE(ReadFile(b + "/config.json").find("\"init\": \"orthogonal\""), std::string::npos);
  EXPECT_NE(Values(a), Values(b));
  OnlineConfig bad = Small(TempDir("init_bad"));
  bad.init = "xavier";
  EXPECT_NE(RunError(bad).find("--init must be torch or orthogonal"), std::string::npos)
      << RunError(bad);
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(OnlineLoopTest, CorruptCheckpointIsOneClearError) {
  const std::string dir = TempDir("corrupt");
  OnlineConfig c = Small(dir);
  c.total_steps = 400;
  c.on_step = [](int64_t step) {
    if (step == 300) throw std::runtime_error("stop");
  };
  EXPECT_THROW(RunOnline(c), std::runtime_error);
  std::string bytes = ReadFile(dir + "/checkpoint/agent-200.bin");
  bytes[bytes.size() / 2] ^= 0x5a;
  WriteFileAtomic(dir + "/checkpoint/agent-200.bin", bytes);
  c.on_step = nullptr;
  try {
    RunOnline(c);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("agent-200.bin"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

// --- reliability: the run folder's lock, --overwrite, checkpoint generations, signals, NaN ---

// Two generations are kept: a damaged newest one falls back to the one before, and the run
// still ends with the metrics of an uninterrupted run.
TEST(OnlineLoopTest, CorruptNewestCheckpointFallsBackToThePreviousOne) {
  const std::string a = TempDir("gen_a"), b = TempDir("gen_b");
  RunOnline(Small(a));
  OnlineConfig c = Small(b);
  c.on_step = [](int64_t step) {
    if (step == 500) throw std::runtime_error("stop");
  };
  EXPECT_THROW(RunOnline(c), std::runtime_error);
  EXPECT_EQ(CheckpointSteps(b + "/checkpoint"), (std::vector<int64_t>{200, 400}));
  std::string bytes = ReadFile(b + "/checkpoint/loop-400.bin");
  bytes[bytes.size() / 2] ^= 0x5a;
  WriteFileAtomic(b + "/checkpoint/loop-400.bin", bytes);
  c.on_step = nullptr;
  testing::internal::CaptureStderr();
  EXPECT_TRUE(RunOnline(c).resumed);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("afbench: warning: checkpoint at step 400 cannot be read"), std::string::npos)
      << err;
  EXPECT_NE(err.find("resuming from the one at step 200"), std::string::npos) << err;
  EXPECT_EQ(Values(a), Values(b));
  EXPECT_EQ(CheckpointSteps(b + "/checkpoint"), (std::vector<int64_t>{400, 600}));
  fs::remove_all(a);
  fs::remove_all(b);
}

// SIGTERM (or SIGINT) mid-run: a checkpoint at the current step, afb::Interrupted, and a resume
// that gives the uninterrupted run's metrics bitwise.
TEST(OnlineLoopTest, StopSignalCheckpointsTheCurrentStepAndResumesBitwise) {
  const std::string a = TempDir("sig_a"), b = TempDir("sig_b");
  RunOnline(Small(a));
  OnlineConfig c = Small(b);
  c.on_step = [](int64_t step) {
    // the real signal, taken by the signal thread; a step or two later the loop sees it
    if (step == 333) ::kill(::getpid(), SIGTERM);
  };
  std::string what;
  try {
    RunOnline(c);
    FAIL() << "no stop";
  } catch (const Interrupted& e) {
    what = e.what();
  }
  StopSignals::Clear();
  const std::string prefix = "stopped by signal 15 at env step ";
  ASSERT_EQ(what.rfind(prefix, 0), 0u) << what;
  const int64_t at = std::stoll(what.substr(prefix.size()));
  EXPECT_GT(at, 333);
  EXPECT_LT(at, 600);
  EXPECT_EQ(ReadFile(b + "/checkpoint/LATEST"), std::to_string(at));
  EXPECT_NE(ReadFile(b + "/events.log").find(fmt::format("interrupted step={} signal=15", at)),
            std::string::npos);
  c.on_step = nullptr;
  EXPECT_TRUE(RunOnline(c).resumed);
  EXPECT_EQ(Values(a), Values(b));
  fs::remove_all(a);
  fs::remove_all(b);
}

// A stop that falls on a checkpoint step: the step's own checkpoint, then the stop's, both at
// that step; the resume is still bitwise.
TEST(OnlineLoopTest, StopSignalOnACheckpointStepResumesBitwise) {
  const std::string a = TempDir("sigck_a"), b = TempDir("sigck_b");
  RunOnline(Small(a));
  OnlineConfig c = Small(b);
  c.on_step = [](int64_t step) {
    if (step == 399) StopSignals::Raise(SIGTERM);  // seen by the step that ends at 400
  };
  EXPECT_THROW(RunOnline(c), Interrupted);
  StopSignals::Clear();
  EXPECT_EQ(ReadFile(b + "/checkpoint/LATEST"), "400");
  c.on_step = nullptr;
  EXPECT_TRUE(RunOnline(c).resumed);
  EXPECT_EQ(Values(a), Values(b));
  fs::remove_all(a);
  fs::remove_all(b);
}

// A second writer on a run folder is refused at once, naming the holder.
TEST(OnlineLoopTest, SecondWriterOnARunFolderIsRefused) {
  const std::string dir = TempDir("lock");
  fs::create_directories(dir);
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  if (child == 0) {
    {
      const RunLock lock(dir);
      const char x = 1;
      (void)!::write(ready[1], &x, 1);
      ::pause();  // held until killed
    }
    ::_exit(0);
  }
  char x = 0;
  ASSERT_EQ(::read(ready[0], &x, 1), 1);
  const std::string error = RunError(Small(dir));
  EXPECT_NE(error.find("is in use by another afbench process (pid " + std::to_string(child) + ")"),
            std::string::npos)
      << error;
  EXPECT_FALSE(fs::exists(dir + "/config.json")) << "the refused writer wrote nothing";
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  // the holder gone (however it ended), the folder is free
  OnlineConfig c = Small(dir);
  c.total_steps = 200;
  EXPECT_NO_THROW(RunOnline(c));
  fs::remove_all(dir);
}

// --overwrite clears only afbench's own run folder, and only afbench's entries in it.
TEST(OnlineLoopTest, OverwriteRefusesAForeignFolderAndKeepsForeignFiles) {
  const std::string dir = TempDir("foreign");
  fs::create_directories(dir + "/mine");
  WriteFileAtomic(dir + "/notes.txt", "my own file");
  OnlineConfig c = Small(dir);
  c.total_steps = 200;
  c.overwrite = true;
  const std::string error = RunError(c);
  EXPECT_NE(error.find("is not an afbench run folder"), std::string::npos) << error;
  EXPECT_EQ(ReadFile(dir + "/notes.txt"), "my own file");
  EXPECT_TRUE(fs::exists(dir + "/mine"));
  EXPECT_FALSE(fs::exists(dir + "/.lock"));
  // a folder that does not exist yet, or holds only afbench's lock, is a fresh run
  const std::string fresh = TempDir("fresh");
  c.run_dir = fresh;
  EXPECT_NO_THROW(RunOnline(c));
  fs::remove_all(fresh);
  fs::create_directories(fresh);
  WriteFileAtomic(fresh + "/.lock", "123\n");
  EXPECT_NO_THROW(RunOnline(c));
  fs::remove_all(fresh);
  // a real run folder: its run is replaced, a file of the user's in it stays
  const std::string run = TempDir("own");
  c.run_dir = run;
  c.overwrite = false;
  RunOnline(c);
  WriteFileAtomic(run + "/keep.txt", "keep");
  c.overwrite = true;
  c.seed = 6;
  EXPECT_NO_THROW(RunOnline(c));
  EXPECT_EQ(ReadFile(run + "/keep.txt"), "keep");
  EXPECT_NE(ReadFile(run + "/config.json").find("\"seed\": 6"), std::string::npos);
  fs::remove_all(dir);
  fs::remove_all(run);
}

TEST(OnlineLoopTest, MethodsRegistry) {
  EXPECT_EQ(AllMethods().size(), 5u);
  EXPECT_EQ(FindMethod("af-guide-sac").report_name, "AF-Guide[SAC]");
  EXPECT_EQ(FindMethod("AF-Guide[TT]").planner, PlannerKind::kTrajectory);
  EXPECT_THROW(FindMethod("ppo"), Error);
}

}  // namespace
}  // namespace afb::online
