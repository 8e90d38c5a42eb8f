// The guided methods in the online loop: the guiding reward, the guide critic's target, beta = 0
// reducing AF-Guide and AF-Guide[SAC] to SAC bitwise, planner state through checkpoints, every
// method end to end on maze2d-umaze and hopper-medium with tiny planners pretrained here, and
// trajectories.csv.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "algos/online/methods.h"
#include "algos/online/online_loop.h"
#include "algos/online/run_folder.h"
#include "algos/planners/planner_cache.h"
#include "algos/sac/sac.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/rng.h"
#include "datagen/maze2d_recipe.h"
#include "datasets/cache.h"
#include "datasets/offline_dataset.h"
#include "datasets/tasks.h"
#include "reports/metric_sink.h"
#include "tests/algos/online/guided_fixture.h"

namespace afb::online {
namespace {

using namespace ::afb::online::testing;  // NOLINT: the fixture's helpers

// --- the guiding reward and the guide critic -------------------------------------------------

TEST(GuideRewardTest, MatchesTheFormulaOnKnownStates) {
  // two envs, three dims: r_g = -sqrt(sum_d ((s' - g) / sigma)^2)
  const float next_obs[6] = {1.0f, 2.0f, 3.0f, -1.0f, 0.0f, 0.5f};
  const float goal[6] = {1.0f, 0.0f, 0.0f, -1.0f, 0.0f, 0.5f};
  const std::vector<float> sigma = {0.5f, 2.0f, 1.5f};
  float r_g[2];
  GuideRewards(next_obs, goal, sigma, 2, r_g);
  EXPECT_FLOAT_EQ(r_g[0], -std::sqrt(0.0f + 1.0f + 4.0f));  // (2/2)^2 + (3/1.5)^2
  EXPECT_EQ(r_g[1], 0.0f);                                  // on target
  const float far[3] = {2.0f, 0.0f, 0.0f}, origin[3] = {0, 0, 0};
  GuideRewards(far, origin, sigma, 1, r_g);
  EXPECT_FLOAT_EQ(r_g[0], -4.0f);  // 2 / 0.5
}

sac::SacConfig GuidedConfig() {
  sac::SacConfig c;
  c.obs_dim = 3;
  c.act_dim = 2;
  c.hidden = {8, 8};
  c.batch_size = 4;
  c.buffer_size = 16;
  c.guide = sac::GuideMode::kCritic;
  c.seed = 21;
  return c;
}

sac::SacBatch HandBatch(float reward_offset, float next_offset, float terminal) {
  sac::SacBatch b;
  b.Allocate(3, 2, 4);
  for (int n = 0; n < 4; ++n) {
    for (int d = 0; d < 3; ++d) {
      b.obs(d, n) = 0.1f * float(n + d);
      b.next_obs(d, n) = next_offset - 0.2f * float(n * d);
    }
    b.act(0, n) = 0.5f - 0.25f * float(n);
    b.act(1, n) = -0.3f + 0.1f * float(n);
    b.reward(0, n) = reward_offset + float(n);
    b.terminated(0, n) = n == 2 ? terminal : 0.0f;
    b.r_g(0, n) = -0.5f * float(n + 1);  // -0.5, -1, -1.5, -2
  }
  return b;
}

// Q_g regresses on r_g itself (gamma 0): with its output layer set to the constant c, the loss is
// mean((c - r_g)^2); and neither env rewards, next states nor terminal flags change its step.
TEST(GuideCriticTest, RegressionTargetIsTheGuidingRewardExactly) {
  const sac::SacBatch batch = HandBatch(0.0f, 0.0f, 0.0f);
  const nn::Mat<float> noise = nn::Mat<float>::Constant(2, 4, 0.3f);
  sac::SacAgent agent(GuidedConfig());
  auto& g = agent.guide();
  const auto& w = g.Find("qf.2.weight").slice;
  const auto& b = g.Find("qf.2.bias").slice;
  g.Param(w).setZero();
  g.Param(b).setConstant(0.25f);
  const sac::SacStats st = agent.UpdateWithNoise(batch, noise, noise);
  double want = 0;
  for (int n = 0; n < 4; ++n) want += std::pow(0.25 - double(batch.r_g(0, n)), 2) / 4;
  EXPECT_NEAR(st.guide_loss, want, 1e-6 * want);
  EXPECT_FLOAT_EQ(float(st.guide_q_mean), 0.25f);

  // Q_g after one step is a function of (s, a, r_g) only.
  sac::SacAgent a1(GuidedConfig()), a2(GuidedConfig());
  a1.UpdateWithNoise(HandBatch(0.0f, 0.0f, 0.0f), noise, noise);
  a2.UpdateWithNoise(HandBatch(7.0f, 3.0f, 1.0f), noise, noise);
  const auto& p1 = a1.guide();
  const auto& p2 = a2.guide();
  ASSERT_EQ(p1.size(), p2.size());
  for (int64_t i = 0; i < p1.size(); ++i) ASSERT_EQ(p1.params()[i], p2.params()[i]) << i;
  // ... while the env critics do see the reward.
  bool critic_differs = false;
  for (int64_t i = 0; i < a1.critic(0).size(); ++i)
    critic_differs |= a1.critic(0).params()[i] != a2.critic(0).params()[i];
  EXPECT_TRUE(critic_differs);
}

// --- the planner's state through a checkpoint ----------------------------------------------

// Save mid-episode (after the 20-step window has slid), load into a fresh planner of the same
// file, and both plan bitwise the same from there: 3 blocks, 2 envs with different episode
// starts, 2 threads.
TEST(PlannerStateTest, SaveLoadContinuesBitwise) {
  Cache::Get().Ensure("hopper-medium", "afdt");
  planners::PlannerLoadOptions o;
  o.updates = Cache::kPlannerUpdates;
  o.planner.threads = 2;
  auto a = planners::LoadCachedPlanner(FindTask("hopper-medium"), "afdt", o);
  auto b = planners::LoadCachedPlanner(FindTask("hopper-medium"), "afdt", o);
  const int N = 3, D = a->obs_dim();
  a->Allocate(N);
  Rng rng(5);
  std::vector<float> obs(D * N), ga(D * N), gb(D * N), reward(N);
  auto step = [&](planners::Planner& p, std::vector<float>& goal, int t) {
    p.Plan(obs.data(), goal.data());
    p.Observe(obs.data(), reward.data());
    if (t == 7) p.Reset(std::vector<uint8_t>{0, 1, 0});
  };
  for (int t = 0; t < 30; ++t) {
    for (float& x : obs) x = float(rng.Normal());
    for (float& r : reward) r = float(rng.Uniform(0, 3));
    step(*a, ga, t);
  }
  BinaryWriter w;
  a->SaveState(w);
  b->Allocate(N);
  BinaryReader r(w.bytes(), "state");
  b->LoadState(r);
  EXPECT_EQ(r.Remaining(), 0u);
  for (int t = 30; t < 60; ++t) {
    for (float& x : obs) x = float(rng.Normal());
    for (float& rr : reward) rr = float(rng.Uniform(0, 3));
    step(*a, ga, t);
    step(*b, gb, t);
    for (int i = 0; i < D * N; ++i) ASSERT_EQ(ga[i], gb[i]) << "step " << t << " entry " << i;
  }
  // a state for another env count is one clear error
  auto c = planners::LoadCachedPlanner(FindTask("hopper-medium"), "afdt", o);
  c->Allocate(N + 1);
  BinaryReader r2(w.bytes(), "state");
  EXPECT_THROW(c->LoadState(r2), Error);
}

// Planning threads only run the fixed env groups: goals are bitwise the same for 1, 2 and 3.
TEST(PlannerStateTest, ThreadCountDoesNotChangeGoals) {
  Cache::Get().Ensure("hopper-medium", "imi");
  const int N = 5;
  std::vector<std::unique_ptr<planners::Planner>> p;
  for (int threads : {1, 2, 3}) {
    planners::PlannerLoadOptions o;
    o.updates = Cache::kPlannerUpdates;
    o.planner.threads = threads;
    p.push_back(planners::LoadCachedPlanner(FindTask("hopper-medium"), "imi", o));
    p.back()->Allocate(N);
  }
  const int D = p[0]->obs_dim();
  Rng rng(9);
  std::vector<float> obs(D * N), reward(N, 1.0f);
  std::vector<std::vector<float>> goal(3, std::vector<float>(D * N));
  for (int t = 0; t < 25; ++t) {
    for (float& x : obs) x = float(rng.Normal());
    for (int k = 0; k < 3; ++k) {
      p[k]->Plan(obs.data(), goal[k].data());
      p[k]->Observe(obs.data(), reward.data());
    }
    ASSERT_EQ(goal[0], goal[1]) << "step " << t;
    ASSERT_EQ(goal[0], goal[2]) << "step " << t;
  }
}

// --- beta = 0 reduces the guided methods to SAC ----------------------------------------------

// On a maze (long episodes, the window slides) and on hopper (early terminations reset the
// planner's envs).
class BetaZeroTest : public ::testing::TestWithParam<std::string> {};

TEST_P(BetaZeroTest, AfGuideWithBetaZeroIsSacBitwise) {
  const std::string task = GetParam();
  const std::string sac_dir = Cache::Get().Dir("b0_sac"), g_dir = Cache::Get().Dir("b0_guide"),
                    g3_dir = Cache::Get().Dir("b3_guide");
  RunOnline(SmallRun(task, "sac", sac_dir));
  OnlineConfig g = SmallRun(task, "af-guide", g_dir);
  g.beta = 0;
  RunOnline(g);
  const Rows sac = Values(sac_dir);
  EXPECT_GT(sac.size(), 20u);
  EXPECT_EQ(sac, Values(g_dir, {"train/guide_"}));
  // with the default beta the guide critic does change the actor
  RunOnline(SmallRun(task, "af-guide", g3_dir));
  EXPECT_NE(sac, Values(g3_dir, {"train/guide_"}));
}

TEST_P(BetaZeroTest, AfGuideSacWithBetaZeroIsSacBitwise) {
  const std::string task = GetParam();
  const std::string sac_dir = Cache::Get().Dir("b0s_sac"), g_dir = Cache::Get().Dir("b0s_guide"),
                    g3_dir = Cache::Get().Dir("b3s_guide");
  RunOnline(SmallRun(task, "sac", sac_dir));
  OnlineConfig g = SmallRun(task, "af-guide-sac", g_dir);
  g.beta = 0;
  RunOnline(g);
  const Rows sac = Values(sac_dir);
  EXPECT_EQ(sac, Values(g_dir, {"train/guide_"}));
  RunOnline(SmallRun(task, "af-guide-sac", g3_dir));
  EXPECT_NE(sac, Values(g3_dir, {"train/guide_"}));
}

INSTANTIATE_TEST_SUITE_P(Tasks, BetaZeroTest, ::testing::Values("maze2d-umaze", "hopper-medium"),
                         [](const auto& info) {
                           std::string s = info.param;
                           for (char& ch : s)
                             if (ch == '-') ch = '_';
                           return s;
                         });

// --- resume with a planner ------------------------------------------------------------------

void ExpectResumeIsBitwise(const std::string& task, const std::string& method, int threads) {
  const std::string a = Cache::Get().Dir("resume_a"), b = Cache::Get().Dir("resume_b");
  OnlineConfig clean = SmallRun(task, method, a);
  clean.planner_threads = threads;
  clean.num_envs = threads;  // one env group per planner thread
  RunOnline(clean);
  OnlineConfig crash = SmallRun(task, method, b);
  crash.planner_threads = threads;
  crash.num_envs = threads;
  crash.on_step = [](int64_t step) {
    if (step == 500) throw std::runtime_error("simulated crash");
  };
  EXPECT_THROW(RunOnline(crash), std::runtime_error);
  EXPECT_EQ(ReadFile(b + "/checkpoint/LATEST"), "400");
  crash.on_step = nullptr;
  EXPECT_TRUE(RunOnline(crash).resumed);
  const Rows va = Values(a);
  EXPECT_GT(va.size(), 20u);
  EXPECT_EQ(va, Values(b));
}

TEST(GuidedLoopTest, ResumeAfterACrashIsBitwiseOnMaze) {
  ExpectResumeIsBitwise("maze2d-umaze", "af-guide", 1);
}

TEST(GuidedLoopTest, ResumeAfterACrashIsBitwiseWithThreeBlocksAndTwoPlannerThreads) {
  ExpectResumeIsBitwise("hopper-medium", "af-guide-imi", 2);
}

// Runs c, then c changed by `change`, each in a folder of its own: the same metric values.
void ExpectSameValues(OnlineConfig c, const std::function<void(OnlineConfig&)>& change,
                      const std::string& name) {
  c.run_dir = Cache::Get().Dir(name + "_a");
  OnlineConfig d = c;
  d.run_dir = Cache::Get().Dir(name + "_b");
  change(d);
  RunOnline(c);
  RunOnline(d);
  const Rows va = Values(c.run_dir);
  EXPECT_GT(va.size(), 10u);
  EXPECT_EQ(va, Values(d.run_dir));
}

TEST(GuidedLoopTest, PlannerThreadsDoNotChangeTheResult) {
  OnlineConfig c = SmallRun("hopper-medium", "af-guide", "");
  c.total_steps = 400;
  c.num_envs = 2;
  ExpectSameValues(
      c, [](OnlineConfig& d) { d.planner_threads = 2; }, "planner_threads");
}

// The planner may run behind the env (planner_lag jobs in flight, the buffer waiting for a
// pending r_g that a batch draws) or be waited for every step: the same numbers.
TEST(GuidedLoopTest, PlannerLagDoesNotChangeTheResult) {
  OnlineConfig c = SmallRun("hopper-medium", "af-guide", "");
  c.planner_lag = 1;
  ExpectSameValues(
      c, [](OnlineConfig& d) { d.planner_lag = 16; }, "planner_lag");
}

// --- every method end to end ------------------------------------------------------------------

class MethodSmokeTest : public ::testing::TestWithParam<std::tuple<std::string, std::string>> {};

TEST_P(MethodSmokeTest, RunsEndToEndWithTheFixedMetricNames) {
  const auto& [task, method] = GetParam();
  ExpectSmokeRun(task, method);
}

INSTANTIATE_TEST_SUITE_P(All, MethodSmokeTest,
                         ::testing::Combine(::testing::Values("maze2d-umaze", "hopper-medium"),
                                            ::testing::Values("sac", "af-guide", "af-guide-sac",
                                                              "af-guide-imi")),
                         [](const auto& info) {
                           std::string s = std::get<0>(info.param) + "_" + std::get<1>(info.param);
                           for (char& ch : s)
                             if (ch == '-') ch = '_';
                           return s;
                         });

// --- trajectories.csv ---------------------------------------------------------------------------

struct CsvRow {
  std::string method;
  int episode = 0, step = 0;
  double x = 0, y = 0;
  bool has_goal = false;
};

std::vector<CsvRow> ReadTrajectories(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, kTrajectoriesHeader);
  std::vector<CsvRow> rows;
  while (std::getline(f, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    EXPECT_EQ(cells.size(), 7u) << line;
    if (cells.size() != 7) continue;
    CsvRow r;
    r.method = cells[0];
    r.episode = std::stoi(cells[1]);
    r.step = std::stoi(cells[2]);
    r.x = std::stod(cells[3]);
    r.y = std::stod(cells[4]);
    r.has_goal = !cells[5].empty();
    EXPECT_EQ(cells[5].empty(), cells[6].empty()) << line;
    rows.push_back(r);
  }
  return rows;
}

TEST(TrajectoriesTest, EveryEvalEpisodeAndThePlannerTargetsOfEpisodeZero) {
  for (const std::string method : {"af-guide", "sac"}) {
    const std::string dir = Cache::Get().Dir("traj_" + method);
    OnlineConfig c = SmallRun("maze2d-umaze", method, dir);
    c.total_steps = 500;  // the final evaluation is at 400
    c.eval_episodes = 3;
    const OnlineResult res = RunOnline(c);
    const std::vector<CsvRow> rows = ReadTrajectories(dir + "/trajectories.csv");
    std::map<int, int> count, goals;
    for (const CsvRow& r : rows) {
      EXPECT_EQ(r.method, FindMethod(method).report_name);
      EXPECT_EQ(r.step, count[r.episode]++) << "steps are consecutive from 0";
      goals[r.episode] += r.has_goal;
      EXPECT_TRUE(std::isfinite(r.x) && std::isfinite(r.y));
    }
    ASSERT_EQ(count.size(), 3u);
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(count[i], res.last_eval.lengths[i] + 1) << "reset state + one per action";
      EXPECT_EQ(goals[i], i == 0 && method == "af-guide" ? res.last_eval.lengths[0] : 0);
    }
  }
}

// --- config and errors ---------------------------------------------------------------------------

TEST(GuidedConfigTest, BetaPresetAndCommitInConfigJson) {
  const std::string dir = Cache::Get().Dir("config");
  OnlineConfig c = SmallRun("maze2d-umaze", "af-guide", dir);
  c.total_steps = 200;
  c.preset = "smoke";
  c.commit = "abc123";
  EXPECT_EQ(c.EffectiveBeta(), 3.0);
  RunOnline(c);
  const std::string json = ReadFile(dir + "/config.json");
  for (const char* s : {"\"beta\": 3.0", "\"preset\": \"smoke\"", "\"commit\": \"abc123\"",
                        "\"planner\": \"afdt\"", "\"guide\": \"critic\""})
    EXPECT_NE(json.find(s), std::string::npos) << s << "\n" << json;
  // another commit is the same run (already finished); another preset or beta is not
  c.commit = "def456";
  EXPECT_TRUE(RunOnline(c).already_finished);
  c.preset = "quick";
  EXPECT_THROW(RunOnline(c), Error);
  c.preset = "smoke";
  c.beta = 1.0;
  EXPECT_THROW(RunOnline(c), Error);
  c.beta = 3.0;  // the default spelled out is the same run
  EXPECT_TRUE(RunOnline(c).already_finished);
  // the task's return-to-go target is not written; another one is another run
  EXPECT_EQ(json.find("rtg_target"), std::string::npos) << json;
  c.rtg_target = 20;
  EXPECT_THROW(RunOnline(c), Error);
  // recorded when set, and such a run resumes as itself
  const std::string dir2 = Cache::Get().Dir("config-rtg");
  OnlineConfig d = SmallRun("maze2d-umaze", "af-guide", dir2);
  d.total_steps = 200;
  d.rtg_target = 20;
  RunOnline(d);
  EXPECT_NE(ReadFile(dir2 + "/config.json").find("\"rtg_target\": 20.0"), std::string::npos)
      << ReadFile(dir2 + "/config.json");
  EXPECT_TRUE(RunOnline(d).already_finished);
  d.rtg_target = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(RunOnline(d), Error);
}

TEST(GuidedConfigTest, BadGuidanceSettingsAreClearErrors) {
  OnlineConfig c = SmallRun("maze2d-umaze", "sac", "/tmp/afb_never_written");
  c.beta = 1.0;
  try {
    RunOnline(c);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--beta"), std::string::npos) << e.what();
  }
  // a return-to-go target only where an AFDT planner reads one
  for (const char* method : {"sac", "af-guide-imi", "af-guide-tt"}) {
    c = SmallRun("maze2d-umaze", method, "/tmp/afb_never_written");
    c.rtg_target = 20;
    try {
      RunOnline(c);
      ADD_FAILURE() << method;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("--rtg-target: method"), std::string::npos) << e.what();
    }
  }
  // a guided method on a bare env has no dataset for its planner
  c = SmallRun("maze2d-umaze", "af-guide", "/tmp/afb_never_written");
  c.task = EnvTask("hopper");
  try {
    RunOnline(c);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--task"), std::string::npos) << e.what();
  }
  // a planner that is not in the cache: the cache's message, naming the command
  c = SmallRun("maze2d-umaze", "af-guide", "/tmp/afb_never_written");
  c.planner_seed = 77;
  try {
    RunOnline(c);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("afbench pretrain --task maze2d-umaze --planner afdt"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists("/tmp/afb_never_written"));
}

}  // namespace
}  // namespace afb::online

// --- no allocation per step ---------------------------------------------------------------------

#include "tests/alloc_counter.h"  // g_allocations (this binary's only copy)

namespace afb::online {
namespace {

// Between evaluations, the loop's steps (plan, act, step, r_g, store, update) allocate nothing.
TEST(GuidedLoopTest, StepsBetweenEvaluationsDoNotAllocate) {
  const std::string dir = Cache::Get().Dir("alloc");
  OnlineConfig c = SmallRun("hopper-medium", "af-guide", dir);
  c.total_steps = 400;
  c.eval_every = 400;
  c.checkpoint_every = 0;
  int64_t at_200 = -1, at_390 = -1;
  c.on_step = [&](int64_t step) {
    if (step == 200) at_200 = g_allocations.load();
    if (step == 390) at_390 = g_allocations.load();
  };
  RunOnline(c);
  ASSERT_GT(at_200, 0) << "the counter counts (set-up allocates)";
  EXPECT_EQ(at_390 - at_200, 0) << "allocations in 190 steps with 38 updates";
}

}  // namespace
}  // namespace afb::online

// --- provenance: a run records its dataset and planner, and a resume on other data is refused ---

namespace afb::online {
namespace {

using namespace ::afb::online::testing;  // NOLINT: the fixture's helpers

TEST(GuidedProvenanceTest, ConfigRecordsTheDatasetAndPlanner) {
  const std::string dir = Cache::Get().Dir("provenance");
  OnlineConfig c = SmallRun("maze2d-umaze", "af-guide", dir);
  c.total_steps = 200;
  RunOnline(c);
  const nlohmann::json j = nlohmann::json::parse(ReadFile(dir + "/config.json"));
  ASSERT_TRUE(j.contains("data")) << j.dump(2);
  const TaskSpec& t = FindTask("maze2d-umaze");
  const data::ActionFreeView view =
      data::ReadActionFreeView(data::FindDatasetFile(t.name, t.d4rl_file));
  EXPECT_EQ(j["data"]["dataset_file"], t.d4rl_file);
  EXPECT_EQ(j["data"]["dataset_hash"], fmt::format("{:016x}", view.content_hash()));
  planners::PretrainConfig pc = planners::DefaultPretrainConfig(t, /*use_rtg=*/true);
  pc.updates = Cache::kPlannerUpdates;
  pc.model.state_dim = view.obs_dim();
  EXPECT_EQ(j["data"]["planner_key"],
            fmt::format("{:016x}", planners::PlannerKey(view.content_hash(), pc)));
  EXPECT_EQ(j["data"]["planner_file_hash"].get<std::string>().size(), 16u);
  // SAC has no planner: nothing to record
  const std::string sac_dir = Cache::Get().Dir("provenance_sac");
  OnlineConfig s = SmallRun("maze2d-umaze", "sac", sac_dir);
  s.total_steps = 200;
  RunOnline(s);
  EXPECT_FALSE(nlohmann::json::parse(ReadFile(sac_dir + "/config.json")).contains("data"));
}

TEST(GuidedProvenanceTest, ResumeOnAReplacedDatasetIsRefusedNamingBothHashes) {
  const std::string task = "maze2d-large";  // a task no other test here uses
  const std::string dir = Cache::Get().Dir("hybrid");
  OnlineConfig crash = SmallRun(task, "af-guide", dir);
  crash.on_step = [](int64_t step) {
    if (step == 500) throw std::runtime_error("simulated crash");
  };
  EXPECT_THROW(RunOnline(crash), std::runtime_error);
  ASSERT_EQ(ReadFile(dir + "/checkpoint/LATEST"), "400");
  const std::string old_hash =
      nlohmann::json::parse(ReadFile(dir + "/config.json"))["data"]["dataset_hash"];

  // the cached dataset is replaced (one reward changed) and a planner pretrained on it
  const TaskSpec& t = FindTask(task);
  const std::string file = data::FindDatasetFile(t.name, t.d4rl_file);
  const std::string original = ReadFile(file);
  data::OfflineDataset d = data::ReadDataset(file);
  d.rewards[10] += 1.0f;
  data::WriteDataset(file, d);
  const data::ActionFreeView view = data::ReadActionFreeView(file);
  planners::PretrainConfig pc = planners::DefaultPretrainConfig(t, /*use_rtg=*/true);
  pc.updates = Cache::kPlannerUpdates;
  planners::PretrainToCache(t, "afdt", view, pc);
  const std::string new_hash = fmt::format("{:016x}", view.content_hash());
  ASSERT_NE(old_hash, new_hash);

  crash.on_step = nullptr;
  std::string error;
  try {
    RunOnline(crash);
  } catch (const Error& e) {
    error = e.what();
  }
  WriteFileAtomic(file, original);  // the other tests' data back
  EXPECT_NE(error.find(old_hash), std::string::npos) << error;
  EXPECT_NE(error.find(new_hash), std::string::npos) << error;
  EXPECT_NE(error.find("would mix two runs"), std::string::npos) << error;
  // the refused resume left the run's files as they were
  EXPECT_EQ(ReadFile(dir + "/checkpoint/LATEST"), "400");
  EXPECT_NE(ReadFile(dir + "/config.json").find(old_hash), std::string::npos);
  // on the original data it resumes
  EXPECT_TRUE(RunOnline(crash).resumed);
}

// A non-finite loss stops the run at once with one line naming the step and the quantity; the
// folder is marked failed, the last good checkpoint stays, and a resume is refused.
TEST(GuidedDivergenceTest, AnAbsurdBetaStopsTheRunAndMarksTheFolder) {
  const std::string dir = Cache::Get().Dir("nan");
  OnlineConfig c = SmallRun("maze2d-umaze", "af-guide", dir);
  c.beta = 1e38;            // finite, so accepted; the actor's objective overflows
  c.learning_starts = 250;  // the checkpoint at 200 comes first
  std::string error;
  try {
    RunOnline(c);
  } catch (const Error& e) {
    error = e.what();
  }
  EXPECT_NE(error.find("run diverged at env step"), std::string::npos) << error;
  EXPECT_NE(error.find("the run folder is marked failed"), std::string::npos) << error;
  const std::optional<RunFailure> f = ReadFailure(dir);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->reason, "diverged");
  EXPECT_GE(f->step, c.learning_starts);
  EXPECT_FALSE(f->quantity.empty());
  EXPECT_NE(ReadFile(dir + "/events.log").find("diverged step="), std::string::npos);
  // the checkpoint before it stays; the run is not resumed onto the same fate
  EXPECT_TRUE(fs::exists(dir + "/checkpoint/LATEST"));
  try {
    RunOnline(c);
    FAIL() << "resumed a diverged run";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("diverged at env step"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace afb::online
