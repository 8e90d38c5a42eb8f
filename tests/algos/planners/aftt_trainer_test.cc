// AFTT pretraining: tokenisation and windows, the warmup + cosine schedule, overfitting a tiny
// dataset (and planning on it inside the data's bounds), determinism across thread counts, the
// planner file round trip and its rejection by the AFDT loader.
#include "algos/planners/aftt_trainer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "algos/planners/planner_cache.h"
#include "algos/planners/planner_kinds.h"
#include "datasets/cache.h"
#include "datasets/offline_dataset.h"
#include "tests/algos/planners/synthetic.h"

namespace afb::planners {
namespace {

using testing::MakeView;

// 6 trajectories of 16 steps on a slow rotation; reward = the first coordinate.
data::ActionFreeView RotationView() {
  return MakeView(
      2, 6, 16,
      [](int j) {
        return std::vector<float>{std::cos(j * 1.0f), std::sin(j * 1.0f)};
      },
      [](int, int, std::vector<float>* s) {
        const float x = (*s)[0], y = (*s)[1], c = std::cos(0.3f), sn = std::sin(0.3f);
        (*s)[0] = c * x - sn * y;
        (*s)[1] = sn * x + c * y;
        return x;
      });
}

TtPretrainConfig Small(int64_t updates) {
  TtPretrainConfig p;
  p.model.bins = 10;
  p.model.hidden = 32;
  p.model.layers = 2;
  p.model.heads = 2;
  p.model.dropout = 0.0;
  p.model.context_len = 4;
  p.batch_size = 16;
  p.updates = updates;
  p.lr = 3e-3;
  p.warmup_fraction = 0.05;
  p.checkpoints = {updates / 2, updates};
  p.valid_batches = 2;
  return p;
}

// The losses of updates 1, 10 and 20 with dropout, against the numbers this arithmetic version
// trains to (kTtTrainArithmetic = 3 in its cache key). A change to the training's numbers fails
// this: raise kTtTrainArithmetic in aftt_trainer.cc and write the new figures here. The tolerance
// leaves room for another CPU's rounding.
TEST(TtTrainerTest, TrainingNumbersAreThoseOfTheirArithmeticVersion) {
  const data::ActionFreeView view = RotationView();
  TtPretrainConfig p = Small(20);
  p.model.dropout = 0.1;
  TtTrainer trainer(view, p);
  std::vector<double> loss;
  for (int i = 0; i < p.updates; ++i) loss.push_back(trainer.Step());
  // updates 1, 10 and 20
  const double want[] = {2.32091272, 1.97145706, 1.85551220};
  const int at[] = {0, 9, 19};
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(loss[at[k]], want[k], 1e-4 * want[k]) << "update " << at[k] + 1;
}

TEST(TtTrainerTest, TokensAndWindowsFollowTheData) {
  const data::ActionFreeView view = RotationView();
  const TtTokens t = TokenizeView(view, 10, 0.99);
  const int M = 4;
  ASSERT_EQ(t.tokens.size(), size_t(M) * view.size());
  // values: discounted future rewards, zero at every trajectory's last step
  for (const auto& tr : view.trajectories()) EXPECT_EQ(t.values[tr.start + tr.length - 1], 0.f);
  EXPECT_NEAR(t.values[0], view.rewards()[1] + 0.99 * t.values[1], 1e-5);
  for (int64_t i = 0; i < view.size(); ++i)
    for (int d = 0; d < 2; ++d)
      EXPECT_LE(std::abs(t.disc.Centre(d, t.tokens[i * M + d]) - view.state(i)[d]),
                0.5 * t.disc.width(d) + 1e-5);
  // a window near a trajectory's end: targets past the end are ignored
  TtTrainer trainer(view, Small(10));
  const int T = 4 * M - 1;
  std::vector<int32_t> tokens(T), targets(T);
  trainer.FillWindows({14}, &tokens, &targets);  // trajectory 0 has transitions 0..15
  for (int p = 0; p < T; ++p) {
    const bool real = (p + 1) / M < 2;
    EXPECT_EQ(targets[p] >= 0, real) << "position " << p;
    if (p < 2 * M) {
      EXPECT_EQ(tokens[p], t.tokens[14 * M + p]);
    }
  }
}

TEST(TtTrainerTest, WarmupThenCosineToTheFloor) {
  EXPECT_NEAR(WarmupCosineLr(1.0, 0, 10, 110, 0.1), 0.1, 1e-12);
  EXPECT_NEAR(WarmupCosineLr(1.0, 8, 10, 110, 0.1), 0.9, 1e-12);
  EXPECT_NEAR(WarmupCosineLr(1.0, 9, 10, 110, 0.1), 1.0, 1e-12);
  EXPECT_NEAR(WarmupCosineLr(1.0, 59, 10, 110, 0.1), 0.5, 1e-12);
  EXPECT_NEAR(WarmupCosineLr(1.0, 109, 10, 110, 0.1), 0.1, 1e-12);
}

TEST(TtTrainerTest, OverfitsATinyDatasetAndPlansInsideItsBounds) {
  const data::ActionFreeView view = RotationView();
  TtPretrainConfig cfg = Small(400);
  cfg.threads = 2;
  TtTrainer trainer(view, cfg);
  const double before = trainer.ValidationLoss();
  const auto cks = trainer.Train();
  ASSERT_EQ(cks.size(), 2u);
  EXPECT_NEAR(before, std::log(10.0), 0.3);
  EXPECT_LT(cks.back().train_loss, 0.35 * before);
  EXPECT_LT(cks.back().valid_loss, 0.5 * before);
  // a planner on the trained weights: goals inside the data's range, near the rotation
  auto net = std::make_shared<TtNet<float>>(trainer.config().model);
  net->params().CopyParamsFrom(trainer.net().params());
  TtPlannerOptions o;
  o.search.horizon = 2;
  o.search.beam_width = 8;
  o.search.top_k_state = 2;
  TtPlanner p(net, trainer.discretizer(), {1.f, 1.f}, o);
  p.Allocate(1);
  const float* s = view.state(3);
  float goal[2];
  p.Plan(s, goal);
  const float* next = view.state(4);
  for (int d = 0; d < 2; ++d) {
    EXPECT_GE(goal[d], trainer.discretizer().lo()[d]);
    EXPECT_LE(goal[d], trainer.discretizer().hi()[d]);
    EXPECT_NEAR(goal[d], next[d], 4 * trainer.discretizer().width(d)) << "dim " << d;
  }
}

TEST(TtTrainerTest, SameNumbersAtAnyThreadCount) {
  const data::ActionFreeView view = RotationView();
  TtPretrainConfig a = Small(20), b = Small(20);
  b.threads = 2;
  TtTrainer ta(view, a), tb(view, b);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(ta.Step(), tb.Step()) << "update " << i;
}

TEST(TtTrainerTest, PlannerFileRoundTripAndKinds) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("afb_aftt_cache_test_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  setenv("AFBENCH_CACHE", dir.c_str(), 1);
  const data::ActionFreeView view = RotationView();
  TaskSpec task;
  task.name = "toy";
  std::string path;
  const PlannerFile f = TtPretrainToCache(task, view, Small(6), {}, &path);
  EXPECT_EQ(path, PlannerCachePath("toy", "tt", TtPlannerKey(view.content_hash(), [] {
                                     TtPretrainConfig c = Small(6);
                                     c.model.state_dim = 2;
                                     return c;
                                   }())));
  const PlannerFile g = LoadPlannerFile(path, "tt");
  EXPECT_EQ(g.task, "toy");
  EXPECT_EQ(g.tt().model.Describe(), f.tt().model.Describe());
  EXPECT_EQ(g.tt().disc.lo(), f.tt().disc.lo());
  EXPECT_EQ(g.tt().disc.hi(), f.tt().disc.hi());
  EXPECT_EQ(g.tt().state_std, f.tt().state_std);
  ASSERT_EQ(g.checkpoints.size(), f.checkpoints.size());
  EXPECT_EQ(g.checkpoints.back().params, f.checkpoints.back().params);
  PlannerLoadOptions o;
  o.tt.search.horizon = 1;  // the tiny model's window is 4 transitions
  EXPECT_EQ(MakePlanner(g, SelectCheckpoint(g), o)->kind(), "tt");
  // asked for as an AFDT planner, the file is refused instead of misread
  EXPECT_THROW(LoadPlannerFile(path, "afdt"), Error);
  EXPECT_THROW(FindPlannerKind("nope"), Error);
  std::filesystem::remove_all(dir);
  unsetenv("AFBENCH_CACHE");
}

// The factory end to end for "tt": a tiny maze2d-medium-shaped file in a private dataset cache,
// TtPretrainToCache with the default model, LoadCachedPlanner(task, "tt") plans with it;
// another seed is an error naming the command.
TEST(TtTrainerTest, PretrainThenLoadCachedPlanner) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("afb_aftt_factory_test_" + std::to_string(::getpid()));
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

  TtPretrainConfig config = DefaultTtPretrainConfig(task);
  config.updates = 2;
  config.valid_batches = 1;
  std::string path;
  TtPretrainToCache(task, view, config, {}, &path);
  EXPECT_TRUE(std::filesystem::exists(path));
  PlannerLoadOptions o;
  o.updates = 2;
  o.tt.search.beam_width = 4;
  EXPECT_THROW(LoadCachedPlanner(FindTask("maze2d-medium"), "tt", o),
               Error);  // valid_batches differs
  config.valid_batches = TtPretrainConfig{}.valid_batches;
  TtPretrainToCache(task, view, config, {}, &path);
  const auto planner = LoadCachedPlanner(FindTask("maze2d-medium"), "tt", o);
  EXPECT_EQ(planner->kind(), "tt");
  EXPECT_EQ(planner->obs_dim(), 4);
  planner->Allocate(1);
  std::vector<float> goal(4);
  planner->Plan(view.state(0), goal.data());
  for (int k = 0; k < 4; ++k) EXPECT_TRUE(std::isfinite(goal[k]));
  o.seed = 5;
  try {
    LoadCachedPlanner(FindTask("maze2d-medium"), "tt", o);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("afbench pretrain --task maze2d-medium --planner tt"),
              std::string::npos)
        << e.what();
  }
  std::filesystem::remove_all(dir);
  unsetenv("AFBENCH_DATA");
  unsetenv("AFBENCH_CACHE");
}

}  // namespace
}  // namespace afb::planners
