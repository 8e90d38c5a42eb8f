// Pretraining: overfitting a tiny dataset; return conditioning (AFDT follows the RTG, AF-Imitation
// the data's average); a planner trained on constant-velocity data predicts the next state;
// checkpoints, determinism across thread counts; the planner file round trip and cache key.
#include "algos/planners/afdt_trainer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "algos/planners/planner_cache.h"
#include "core/atomic_file.h"
#include "datasets/offline_dataset.h"
#include "tests/algos/planners/synthetic.h"

namespace afb::planners {
namespace {

using testing::MakeView;

PretrainConfig Small(int64_t updates, bool use_rtg = true) {
  PretrainConfig p;
  p.model.hidden = 32;
  p.model.blocks = 1;
  p.model.heads = 1;
  p.model.dropout = 0.0;
  p.model.context_len = 5;
  p.model.max_timestep = 64;
  p.model.use_rtg = use_rtg;
  p.batch_size = 32;
  p.updates = updates;
  p.lr = 1e-3;
  p.weight_decay = 1e-4;
  p.warmup_steps = 50;
  p.checkpoints = {updates / 2, updates};
  p.valid_batches = 2;
  return p;
}

PlannerStats StatsOf(const data::ActionFreeView& v, double rtg_target, double rtg_scale) {
  PlannerStats s;
  s.state_mean.assign(v.state_mean().begin(), v.state_mean().end());
  s.state_std.assign(v.state_std().begin(), v.state_std().end());
  s.delta_mean.assign(v.delta_mean().begin(), v.delta_mean().end());
  s.delta_std.assign(v.delta_std().begin(), v.delta_std().end());
  s.rtg_target = rtg_target;
  s.rtg_scale = rtg_scale;
  return s;
}

std::shared_ptr<AfdtNet<float>> Copy(AfdtNet<float>& net) {
  auto out = std::make_shared<AfdtNet<float>>(net.config());
  out->params().CopyParamsFrom(net.params());
  return out;
}

// The losses of updates 1, 15 and 30 with dropout, against the numbers this arithmetic version
// trains to (its cache key says kAfdtTrainArithmetic = 1). A change to the training's numbers
// (sampling, initialisation, dropout draws, the order of the sums beyond rounding) fails this:
// raise kAfdtTrainArithmetic in afdt_trainer.cc, so that cached planners of the old numbers are not
// reused, and write the new figures here. The tolerance leaves room for another CPU's rounding.
TEST(AfdtTrainerTest, TrainingNumbersAreThoseOfTheirArithmeticVersion) {
  Rng noise(7);
  const auto view = MakeView(
      3, 6, 16, [](int j) { return std::vector<float>(3, 0.1f * float(j)); },
      [&](int, int, std::vector<float>* s) {
        for (float& x : *s) x += float(noise.Normal());
        return (*s)[0];
      });
  for (const bool use_rtg : {true, false}) {  // AFDT, AF-Imitation
    PretrainConfig p = Small(30, use_rtg);
    p.model.dropout = 0.1;
    p.batch_size = 8;
    AfdtTrainer trainer(view, p);
    std::vector<double> loss;
    for (int i = 0; i < p.updates; ++i) loss.push_back(trainer.Step());
    // updates 1, 15 and 30
    const std::vector<double> want =
        use_rtg ? std::vector<double>{1.02461457, 0.805969536, 0.743612349}
                : std::vector<double>{0.836295754, 0.809800655, 0.695227116};
    const int at[] = {0, 14, 29};
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(loss[at[k]], want[k], 1e-4 * want[k])
          << "use_rtg " << use_rtg << ", update " << at[k] + 1;
  }
}

// 4 random-walk trajectories of 12 steps: the loss falls far below its start.
TEST(AfdtTrainerTest, OverfitsATinyDataset) {
  Rng noise(2);
  const auto view = MakeView(
      3, 4, 12, [](int) { return std::vector<float>(3, 0.f); },
      [&](int, int, std::vector<float>* s) {
        for (float& x : *s) x += float(noise.Normal());
        return 1.f;
      });
  PretrainConfig p = Small(600);
  p.batch_size = 8;
  AfdtTrainer trainer(view, p);
  const double first = trainer.Step();
  double last = 0;
  for (int i = 1; i < p.updates; ++i) last = trainer.Step();
  EXPECT_LT(last, 0.25 * first) << "first " << first << " last " << last;
}

// Three kinds of trajectory from the same start: up (+1/step, reward 1), still (0, reward 0.5),
// down (-1/step, reward 0). AFDT at step 0 follows the RTG it is given; AF-Imitation, which
// cannot tell them apart at step 0, predicts the median = mean move, 0.
TEST(AfdtTrainerTest, HighReturnGoesUpLowReturnGoesDownImitationAverages) {
  const int kLen = 10;
  auto make = [&] {
    return MakeView(
        1, 60, kLen, [](int) { return std::vector<float>{0.f}; },
        [](int j, int, std::vector<float>* s) {
          const int kind = j % 3;  // 0 up, 1 still, 2 down
          (*s)[0] += kind == 0 ? 1.f : kind == 1 ? 0.f : -1.f;
          return kind == 0 ? 1.f : kind == 1 ? 0.5f : 0.f;
        });
  };
  const auto view = make();
  const double scale = 10;
  auto first_move = [&](AfdtNet<float>& net, double rtg_target) {
    AfdtPlanner planner(Copy(net), StatsOf(view, rtg_target, scale));
    planner.Allocate(1);
    const float obs[] = {0.f};
    float goal[1];
    planner.Plan(obs, goal);
    return goal[0] - obs[0];
  };
  PretrainConfig p = Small(800);
  p.rtg_scale = scale;
  AfdtTrainer afdt(view, p);
  afdt.Train();
  const double up = first_move(afdt.net(), kLen * 1.0), down = first_move(afdt.net(), 0.0);
  EXPECT_GT(up, 0.7) << "high RTG should move up (low RTG: " << down << ")";
  EXPECT_LT(down, -0.7) << "low RTG should move down";
  PretrainConfig pi = Small(800, /*use_rtg=*/false);
  pi.rtg_scale = scale;
  AfdtTrainer imi(view, pi);
  imi.Train();
  const double mid = first_move(imi.net(), kLen * 1.0);
  EXPECT_LT(std::abs(mid), 0.3) << "imitation should predict the average move";
}

// Constant velocity per trajectory: state (x, v), x' = x + v. After training, the planner's
// goal after a few steps is (x + v, v) within a small fraction of the step.
TEST(AfdtTrainerTest, PlannerPredictsConstantVelocityDynamics) {
  const auto view = MakeView(
      2, 40, 30,
      [](int j) {
        return std::vector<float>{float(j % 7) - 3.f, 0.5f + 0.05f * float(j)};
      },
      [](int, int, std::vector<float>* s) {
        (*s)[0] += (*s)[1];
        return 1.f;
      });
  AfdtTrainer trainer(view, Small(1500, /*use_rtg=*/false));
  trainer.Train();
  AfdtPlanner planner(Copy(trainer.net()), StatsOf(view, 30, 10));
  planner.Allocate(2);
  const float v[2] = {0.8f, 1.9f};
  float obs[4] = {-1.f, v[0], 2.f, v[1]}, goal[4], reward[2] = {1.f, 1.f};
  double worst = 0;
  for (int t = 0; t < 10; ++t) {
    planner.Plan(obs, goal);
    if (t >= 2)
      for (int e = 0; e < 2; ++e) {
        worst = std::max(worst, double(std::abs(goal[2 * e] - (obs[2 * e] + v[e]))));
        worst = std::max(worst, double(std::abs(goal[2 * e + 1] - v[e])));
      }
    planner.Observe(obs, reward);
    for (int e = 0; e < 2; ++e) obs[2 * e] += v[e];
  }
  EXPECT_LT(worst, 0.1) << "velocities 0.8 and 1.9 per step";
}

TEST(AfdtTrainerTest, CheckpointsAndSameNumbersAtAnyThreadCount) {
  const auto view = MakeView(
      2, 20, 15,
      [](int j) {
        return std::vector<float>{float(j), 0.f};
      },
      [](int, int t, std::vector<float>* s) {
        (*s)[1] += std::sin(float(t));
        return 0.1f * float(t);
      });
  PretrainConfig p = Small(40);
  p.model.dropout = 0.1;
  p.checkpoints = {10, 25, 100};
  AfdtTrainer one(view, p);
  const auto ck = one.Train();
  ASSERT_EQ(ck.size(), 3u);  // 10, 25 and the last (40)
  EXPECT_EQ(ck[0].update, 10);
  EXPECT_EQ(ck[2].update, 40);
  EXPECT_GT(ck[2].valid_loss, 0.0);
  p.threads = 2;
  AfdtTrainer two(view, p);
  const auto ck2 = two.Train();
  ASSERT_EQ(ck2.size(), 3u);
  EXPECT_EQ(ck2[2].params, ck[2].params);
  EXPECT_EQ(ck2[2].valid_loss, ck[2].valid_loss);

  // planner file round trip; checkpoint selection
  PlannerFile f;
  f.task = "toy";
  f.kind = "afdt";
  f.train_config = p.Describe();
  f.dataset_hash = view.content_hash();
  f.payload = AfdtPayload{.model = one.config().model, .stats = StatsOf(view, 5, 10)};
  f.checkpoints = ck;
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("afdt_trainer_test_" + std::to_string(::getpid()) + ".afb"))
                               .string();
  SavePlannerFile(path, f);
  const PlannerFile g = LoadPlannerFile(path, "afdt");
  EXPECT_EQ(g.task, "toy");
  EXPECT_EQ(g.afdt().model.Describe(), f.afdt().model.Describe());
  ASSERT_EQ(g.checkpoints.size(), 3u);
  EXPECT_EQ(g.checkpoints[1].params, ck[1].params);
  EXPECT_EQ(g.afdt().stats.delta_std, f.afdt().stats.delta_std);
  EXPECT_EQ(SelectCheckpoint(g, 25), 1);
  EXPECT_THROW(SelectCheckpoint(g, 7), Error);
  int best = 0;
  for (int i = 0; i < 3; ++i)
    if (ck[i].valid_loss < ck[best].valid_loss) best = i;
  EXPECT_EQ(SelectCheckpoint(g), best);
  EXPECT_NO_THROW(MakePlanner(g, best));
  // a flipped byte is caught by the checksum
  {
    std::string bytes = ReadFile(path);
    bytes[bytes.size() / 2] ^= 0x5a;
    WriteFileAtomic(path, bytes);
  }
  EXPECT_THROW(LoadPlannerFile(path, "afdt"), Error);
  std::filesystem::remove(path);
}

// A checkpoint with a non-finite loss is never the default, asking for it by update count is one
// line saying why, and a file where every loss is non-finite has no planner to give.
TEST(PlannerCacheTest, CheckpointSelectionSkipsNonFiniteLosses) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Checkpoint> cks(3);
  cks[0] = {.update = 1000, .train_loss = 0.5, .valid_loss = 0.4};
  cks[1] = {.update = 2000, .train_loss = nan, .valid_loss = nan};
  cks[2] = {.update = 3000, .train_loss = 0.3, .valid_loss = 0.35};
  EXPECT_EQ(SelectCheckpoint(cks, "hopper-medium", "afdt"), 2);
  cks[2].valid_loss = -std::numeric_limits<double>::infinity();
  EXPECT_EQ(SelectCheckpoint(cks, "hopper-medium", "afdt"), 0);
  EXPECT_EQ(SelectCheckpoint(cks, "hopper-medium", "afdt", 1000), 0);
  try {
    SelectCheckpoint(cks, "hopper-medium", "afdt", 2000);
    ADD_FAILURE() << "a non-finite checkpoint was selected";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("the checkpoint at 2000 updates has a non-finite loss"),
              std::string::npos)
        << e.what();
  }
  for (Checkpoint& c : cks) c.valid_loss = nan;
  EXPECT_THROW(SelectCheckpoint(cks, "hopper-medium", "afdt"), Error);
}

TEST(PlannerCacheTest, KeyDependsOnDataAndConfigAndMissingPlannerSaysHowToMakeIt) {
  PretrainConfig a, b;
  b.updates = 1000;
  EXPECT_NE(PlannerKey(1, a), PlannerKey(2, a));
  EXPECT_NE(PlannerKey(1, a), PlannerKey(1, b));
  b = a;
  b.threads = 2;  // threads never change the result
  EXPECT_EQ(PlannerKey(1, a), PlannerKey(1, b));
  setenv("AFBENCH_CACHE", "/tmp/afb-planner-test-cache", 1);
  EXPECT_EQ(PlannerCachePath("maze2d-medium", "afdt", 0xabc),
            "/tmp/afb-planner-test-cache/planners/maze2d-medium-afdt-0000000000000abc.afb");
}

}  // namespace
}  // namespace afb::planners

namespace afb::planners {
namespace {

// The factory end to end: a tiny maze2d-medium-shaped file in a private dataset cache,
// PretrainToCache, then LoadCachedPlanner finds it by (dataset hash, config); another seed
// is a clear error naming the command that makes it.
TEST(PlannerCacheTest, PretrainThenLoadCachedPlanner) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("afb_planner_factory_test_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  setenv("AFBENCH_DATA", (dir / "data").c_str(), 1);
  setenv("AFBENCH_CACHE", (dir / "cache").c_str(), 1);
  const TaskSpec& task = FindTask("maze2d-medium");
  data::OfflineDataset d;
  d.obs_dim = 4;
  d.act_dim = 2;
  for (int j = 0; j < 12; ++j)
    for (int t = 0; t < 25; ++t) {
      for (int k = 0; k < 4; ++k) d.observations.push_back(0.1f * float(t * (k + 1) + j));
      d.actions.insert(d.actions.end(), {0.f, 0.f});
      d.rewards.push_back(t == 24 ? 1.f : 0.f);
      d.terminals.push_back(0);
      d.timeouts.push_back(t == 24);
    }
  d.size = int64_t(d.rewards.size());
  d.metadata[data::kMetaRecipe] = std::string("test");
  d.metadata[data::kMetaSeed] = int64_t{0};
  std::filesystem::create_directories(dir / "data");
  data::WriteDataset((dir / "data" / task.d4rl_file).string(), d);
  const data::ActionFreeView view =
      data::ReadActionFreeView((dir / "data" / task.d4rl_file).string());

  PretrainConfig config = DefaultPretrainConfig(task, /*use_rtg=*/true);
  config.updates = 3;
  std::string path;
  const PlannerFile f = PretrainToCache(task, "afdt", view, config, {}, &path);
  EXPECT_TRUE(std::filesystem::exists(path));
  EXPECT_EQ(f.afdt().stats.rtg_target, task.rtg_target);
  PlannerLoadOptions o;
  o.updates = 3;
  const auto planner = LoadCachedPlanner(FindTask("maze2d-medium"), "afdt", o);
  EXPECT_EQ(planner->kind(), "afdt");
  EXPECT_EQ(planner->obs_dim(), 4);
  planner->Allocate(2);
  o.seed = 5;
  try {
    LoadCachedPlanner(FindTask("maze2d-medium"), "afdt", o);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("afbench pretrain --task maze2d-medium --planner afdt"),
              std::string::npos)
        << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace afb::planners
