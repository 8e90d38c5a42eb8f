// Resumable pretraining (pretrain_state.h) for afdt, imi and tt at small sizes: a pretraining
// stopped once before and once after a checkpoint, resumed at another thread count and with
// other save times, writes the planner file an unstopped one writes, byte for byte; a damaged or
// foreign state file is a warning and a start from update 0; a restart replaces the state.
#include "algos/planners/pretrain_state.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "algos/planners/planner_cache.h"
#include "core/atomic_file.h"
#include "core/binary_io.h"
#include "core/rng.h"
#include "core/stop_signals.h"
#include "datasets/offline_dataset.h"

namespace afb::planners {
namespace {

namespace fs = std::filesystem;
using ::testing::internal::CaptureStderr;
using ::testing::internal::CaptureStdout;
using ::testing::internal::GetCapturedStderr;
using ::testing::internal::GetCapturedStdout;

constexpr int64_t kUpdates = 40;

// 12 random-walk trajectories of 8 to 19 steps (a real 9/3 split; epochs end inside batches).
data::ActionFreeView VaryingWalkView() {
  Rng noise(7);
  data::OfflineDataset d;
  d.obs_dim = 3;
  d.act_dim = 1;
  for (int j = 0; j < 12; ++j) {
    std::vector<float> s(3, 0.f);
    const int length = 8 + j;
    for (int t = 0; t < length; ++t) {
      d.observations.insert(d.observations.end(), s.begin(), s.end());
      for (float& x : s) x += float(noise.Normal());
      d.actions.push_back(0);
      d.rewards.push_back(s[0]);
      d.terminals.push_back(0);
      d.timeouts.push_back(t == length - 1);
    }
  }
  d.size = int64_t(d.rewards.size());
  return data::ActionFreeView(std::move(d));
}

// Dropout on, two shards, a checkpoint at 10 and 25 (and the last, 40).
PretrainConfig SmallAfdt(bool use_rtg, int threads, uint64_t seed = 0) {
  PretrainConfig p;
  p.model.hidden = 32;
  p.model.blocks = 1;
  p.model.heads = 2;
  p.model.dropout = 0.1;
  p.model.context_len = 5;
  p.model.max_timestep = 64;
  p.model.use_rtg = use_rtg;
  p.batch_size = 8;
  p.updates = kUpdates;
  p.lr = 1e-3;
  p.warmup_steps = 10;
  p.checkpoints = {10, 25};
  p.valid_batches = 2;
  p.seed = seed;
  p.shards = 2;
  p.threads = threads;
  return p;
}

TtPretrainConfig SmallTt(int threads) {
  TtPretrainConfig p;
  p.model.bins = 10;
  p.model.hidden = 32;
  p.model.layers = 1;
  p.model.heads = 2;
  p.model.dropout = 0.1;
  p.model.context_len = 3;
  p.batch_size = 8;
  p.updates = kUpdates;
  p.lr = 3e-3;
  p.warmup_fraction = 0.1;
  p.checkpoints = {10, 25};
  p.valid_batches = 2;
  p.shards = 2;
  p.threads = threads;
  return p;
}

struct Outcome {
  bool interrupted = false;
  std::string what;  // the Interrupted message
  std::vector<Checkpoint> checkpoints;
  std::string path;  // the planner file
};

class PretrainStateTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("afb_pretrain_state_" + GetParam() + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    setenv("AFBENCH_CACHE", dir_.c_str(), 1);
    StopSignals::Clear();
  }
  void TearDown() override {
    StopSignals::Clear();
    unsetenv("AFBENCH_CACHE");
    fs::remove_all(dir_);
  }

  // Pretrains the test's kind at `threads`; stop_at > 0 raises SIGTERM at that update.
  Outcome Pretrain(int threads, int64_t stop_at = 0, PretrainStateOptions options = {},
                   uint64_t seed = 0) {
    TaskSpec task;
    task.name = "toy";
    const std::string kind = GetParam();
    auto progress = [&](int64_t update, double) {
      if (update == stop_at) StopSignals::Raise(SIGTERM);
    };
    Outcome o;
    try {
      if (kind == "tt") {
        TtPretrainConfig c = SmallTt(threads);
        c.seed = seed;
        o.checkpoints = TtPretrainToCache(task, view_, c, progress, &o.path, options).checkpoints;
      } else {
        o.checkpoints = PretrainToCache(task, kind, view_, SmallAfdt(kind == "afdt", threads, seed),
                                        progress, &o.path, options)
                            .checkpoints;
      }
    } catch (const Interrupted& e) {
      o.interrupted = true;
      o.what = e.what();
    }
    StopSignals::Clear();
    return o;
  }

  // The state file of the test's kind at `seed` (beside its planner file).
  std::string StatePath(uint64_t seed = 0) const {
    const std::string kind = GetParam();
    uint64_t key;
    if (kind == "tt") {
      TtPretrainConfig c = SmallTt(1);
      c.seed = seed;
      c.model.state_dim = view_.obs_dim();
      key = TtPlannerKey(view_.content_hash(), c);
    } else {
      PretrainConfig c = SmallAfdt(kind == "afdt", 1, seed);
      c.model.state_dim = view_.obs_dim();
      key = PlannerKey(view_.content_hash(), c);
    }
    return PretrainStatePath(PlannerCachePath("toy", kind, key));
  }

  // An unstopped pretraining: its checkpoints and planner file bytes (then removed).
  void Reference() {
    const Outcome ref = Pretrain(1);
    ASSERT_FALSE(ref.interrupted);
    ASSERT_EQ(ref.checkpoints.size(), 3u);
    ref_ = ref.checkpoints;
    ref_file_ = ReadFile(ref.path);
    fs::remove(ref.path);
  }

  // The checkpoints and the planner file equal the reference's, bit for bit.
  void ExpectReference(const Outcome& o) {
    ASSERT_FALSE(o.interrupted) << o.what;
    ASSERT_EQ(o.checkpoints.size(), ref_.size());
    for (size_t i = 0; i < ref_.size(); ++i) {
      EXPECT_EQ(o.checkpoints[i].update, ref_[i].update) << "checkpoint " << i;
      EXPECT_EQ(std::bit_cast<uint64_t>(o.checkpoints[i].train_loss),
                std::bit_cast<uint64_t>(ref_[i].train_loss))
          << "checkpoint " << i << ": " << o.checkpoints[i].train_loss << " vs "
          << ref_[i].train_loss;
      EXPECT_EQ(std::bit_cast<uint64_t>(o.checkpoints[i].valid_loss),
                std::bit_cast<uint64_t>(ref_[i].valid_loss))
          << "checkpoint " << i << ": " << o.checkpoints[i].valid_loss << " vs "
          << ref_[i].valid_loss;
      EXPECT_TRUE(o.checkpoints[i].params == ref_[i].params) << "checkpoint " << i;
    }
    EXPECT_TRUE(ReadFile(o.path) == ref_file_) << "the planner files differ";
    EXPECT_FALSE(fs::exists(PretrainStatePath(o.path))) << "the state file is left behind";
  }

  data::ActionFreeView view_ = VaryingWalkView();
  fs::path dir_;
  std::vector<Checkpoint> ref_;
  std::string ref_file_;
};

// Stopped at 7 (before the checkpoint at 10) on one thread, resumed on two and stopped at 18
// (after it) saving after every update, resumed on one to the end: the unstopped result.
TEST_P(PretrainStateTest, StoppedTwiceAndResumedIsBitwiseTheUnstoppedRun) {
  Reference();
  const std::string state = StatePath();

  const Outcome first = Pretrain(1, /*stop_at=*/7);
  ASSERT_TRUE(first.interrupted);
  EXPECT_EQ(first.what.rfind("stopped by signal 15 at update 7 of 40; the " + GetParam() +
                                 " pretraining state of toy is written and the same command "
                                 "resumes it (" +
                                 state + ")",
                             0),
            0u)
      << first.what;
  EXPECT_TRUE(fs::exists(state));

  CaptureStdout();
  const Outcome second = Pretrain(2, /*stop_at=*/18, {.save_seconds = 0});
  std::string out = GetCapturedStdout();
  ASSERT_TRUE(second.interrupted);
  EXPECT_NE(out.find("resuming " + GetParam() + " pretraining of toy at update 7 (" + state + ")"),
            std::string::npos)
      << out;

  CaptureStdout();
  const Outcome last = Pretrain(1);
  out = GetCapturedStdout();
  EXPECT_NE(out.find("resuming " + GetParam() + " pretraining of toy at update 18 (" + state + ")"),
            std::string::npos)
      << out;
  ExpectReference(last);
}

// A stop on a checkpoint's own update: the checkpoint is in the state, recorded once.
TEST_P(PretrainStateTest, StopOnACheckpointUpdateResumesBitwise) {
  Reference();
  ASSERT_TRUE(Pretrain(1, /*stop_at=*/25).interrupted);
  CaptureStdout();
  const Outcome last = Pretrain(2);
  const std::string out = GetCapturedStdout();
  EXPECT_NE(out.find("at update 25 ("), std::string::npos) << out;
  ExpectReference(last);
}

// A damaged file, garbage, and the state of another pretraining (seed 1) under this one's name:
// each one warning line naming the file, then training from update 0 to the unstopped result.
TEST_P(PretrainStateTest, DamagedOrForeignStateWarnsAndStartsFromZero) {
  Reference();
  const std::string state = StatePath();
  const auto resume_warns = [&](const std::string& expected) {
    CaptureStdout();
    CaptureStderr();
    const Outcome o = Pretrain(1);
    const std::string out = GetCapturedStdout(), err = GetCapturedStderr();
    EXPECT_EQ(out.find("resuming"), std::string::npos) << out;
    EXPECT_EQ(err.rfind("afbench: warning: " + state, 0), 0u) << err;
    EXPECT_NE(err.find(expected), std::string::npos) << err;
    EXPECT_NE(err.find("; the " + GetParam() + " pretraining of toy starts from update 0\n"),
              std::string::npos)
        << err;
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
    ExpectReference(o);
    fs::remove(o.path);
  };

  // the state of a pretraining stopped at 12
  const auto stopped = [&] {
    EXPECT_TRUE(Pretrain(1, /*stop_at=*/12).interrupted);
    return ReadFile(state);
  };
  constexpr std::string_view kMagic = "AFBPTRST";
  const auto payload = [&] {
    return LoadBinaryFile(state, kMagic, kPretrainStateVersion, "pretraining state");
  };

  // one byte flipped inside the payload
  std::string bytes = stopped();
  bytes[bytes.size() / 2] ^= 0x40;
  WriteFileAtomic(state, bytes);
  resume_warns("checksum mismatch");
  // another tag, another version
  bytes = stopped();
  bytes[0] = 'X';
  WriteFileAtomic(state, bytes);
  resume_warns("not a pretraining state file (magic 'XFBPTRST'");
  bytes = stopped();
  bytes[8] = 99;
  WriteFileAtomic(state, bytes);
  resume_warns("pretraining state format version 99 is not supported");
  // sealed payloads of the wrong size: cut short, one byte too many
  stopped();
  SaveBinaryFile(state, kMagic, kPretrainStateVersion, payload().substr(0, payload().size() / 2));
  resume_warns("truncated or corrupt");
  stopped();
  SaveBinaryFile(state, kMagic, kPretrainStateVersion, payload() + "x");
  resume_warns("corrupt pretraining state: data after its end (1 bytes)");
  // not a state file at all
  WriteFileAtomic(state, "not a pretraining state");
  resume_warns("not a valid pretraining state file");

  // another pretraining's state, renamed
  ASSERT_TRUE(Pretrain(1, /*stop_at=*/12, {}, /*seed=*/1).interrupted);
  fs::rename(StatePath(1), state);
  resume_warns("the state of another pretraining");
}

// --force: a restart ignores the state, replaces it when stopped, and the next run resumes the
// new one; the end result is the unstopped one.
TEST_P(PretrainStateTest, RestartReplacesTheState) {
  Reference();
  ASSERT_TRUE(Pretrain(1, /*stop_at=*/20).interrupted);
  CaptureStdout();
  const Outcome restarted = Pretrain(1, /*stop_at=*/5, {.restart = true});
  std::string out = GetCapturedStdout();
  ASSERT_TRUE(restarted.interrupted);
  EXPECT_EQ(out.find("resuming"), std::string::npos) << out;
  CaptureStdout();
  const Outcome last = Pretrain(2);
  out = GetCapturedStdout();
  EXPECT_NE(out.find("at update 5 ("), std::string::npos) << out;
  ExpectReference(last);
}

INSTANTIATE_TEST_SUITE_P(Kinds, PretrainStateTest, ::testing::Values("afdt", "imi", "tt"),
                         [](const auto& info) { return info.param; });

}  // namespace
}  // namespace afb::planners
