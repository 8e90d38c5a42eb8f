// AF-Guide[TT]'s beam-search settings in the online loop (OnlineConfig::tt_search): recorded in
// config.json for af-guide-tt only, validated with one clear line, forwarded to the planner, part
// of the run's identity on resume. A tiny AFTT planner in the default planner's cache slot
// (Cache::EnsureTinyTt) keeps every run here to a second or two.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "algos/online/plan_pipeline.h"
#include "algos/planners/aftt_planner.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "suite/presets.h"
#include "tests/algos/online/guided_fixture.h"

namespace afb::online {
namespace {

using namespace ::afb::online::testing;  // NOLINT: the fixture's helpers

constexpr const char* kTask = "maze2d-umaze";

// The smoke and quick presets' search (beam 4 x 1, horizon 2, context 2, replan every 2).
TtSearch Cheap() { return FindPreset("quick").tt_search; }

// 200 env steps of AF-Guide[TT] with the tiny planner, one evaluation at the end.
OnlineConfig TtRun(const std::string& dir) {
  OnlineConfig c = SmallRun(kTask, "sac", dir);  // (sac: SmallRun pretrains no planner)
  c.method = "af-guide-tt";
  c.planner_updates = Cache::kTinyTtUpdates;
  c.total_steps = 200;
  c.tt_search = Cheap();
  Cache::Get().EnsureTinyTt(kTask);
  return c;
}

std::vector<std::string> Keys(const nlohmann::ordered_json& j) {
  std::vector<std::string> k;
  for (const auto& [key, value] : j.items()) k.push_back(key);
  return k;
}

// The keys of config.json (format 2); af-guide-tt adds tt_search after planner_seed.
const std::vector<std::string> kKeys = {"format",
                                        "task",
                                        "env",
                                        "method",
                                        "seed",
                                        "total_steps",
                                        "num_envs",
                                        "learning_starts",
                                        "train_every",
                                        "eval_every",
                                        "eval_episodes",
                                        "checkpoint_every",
                                        "buffer_size",
                                        "batch_size",
                                        "capsule_inertia",
                                        "target_entropy",
                                        "init",
                                        "ref_min",
                                        "ref_max",
                                        "planner",
                                        "guide",
                                        "beta",
                                        "planner_updates",
                                        "planner_checkpoint",
                                        "planner_seed",
                                        "preset",
                                        "commit",
                                        "gemm",
                                        "afbench_version"};

// The run's search reaches the planner's options field by field, fp16 weights included, with a
// sampling seed of the run's own.
TEST(TtSearchTest, EveryFieldReachesThePlannerOptions) {
  OnlineConfig c;
  c.method = "af-guide-tt";
  c.seed = 3;
  c.tt_search = FindPreset("quick").tt_search;
  const planners::TtPlannerOptions o = PlannerLoadOptionsFor(c).tt;
  EXPECT_EQ(o.search, c.tt_search);
  EXPECT_EQ(o.search.weights, nn::WeightFormat::kFp16);
  EXPECT_EQ(o.seed, SeedFor(3, "tt-search"));
  c.seed = 4;
  EXPECT_NE(o.seed, PlannerLoadOptionsFor(c).tt.seed);
  c.tt_search = FindPreset("paper").tt_search;
  EXPECT_EQ(PlannerLoadOptionsFor(c).tt.search.weights, nn::WeightFormat::kFp32);
}

TEST(TtSearchTest, ConfigJsonRecordsTheSearchForAfGuideTtOnly) {
  const std::string dir = Cache::Get().Dir("tt_config");
  OnlineConfig c = TtRun(dir);
  c.tt_search = {.beam_width = 3,
                 .expansion = 2,
                 .horizon = 2,
                 .context_transitions = 1,
                 .replan_every = 2,
                 .top_k_state = 5,
                 .weights = nn::WeightFormat::kFp16};
  RunOnline(c);
  const auto j = nlohmann::ordered_json::parse(ReadFile(dir + "/config.json"));
  std::vector<std::string> keys = kKeys;
  keys.insert(keys.begin() + 25, "tt_search");
  keys.insert(keys.begin() + 26, "data");  // the dataset and planner it trained on
  EXPECT_EQ(Keys(j), keys);
  EXPECT_EQ(j["tt_search"].dump(),
            R"({"beam_width":3,"expansion":2,"horizon":2,"context_transitions":1,)"
            R"("replan_every":2,"top_k_state":5,"weight_bits":16})");
  EXPECT_NE(ReadFile(dir + "/events.log")
                .find("tt_search=\"beam 3 x 2, horizon 2, context 1, replan every 2, top-k 5, "
                      "fp16 weights\""),
            std::string::npos)
      << ReadFile(dir + "/events.log");

  // every other method: no tt_search key, whatever tt_search holds
  for (const MethodSpec& m : AllMethods()) {
    if (m.planner == PlannerKind::kTrajectory) continue;
    OnlineConfig o = SmallRun(kTask, "sac", Cache::Get().Dir("tt_config_other"));
    o.method = m.cli_name;
    const std::string before = o.ToJson();
    EXPECT_EQ(Keys(nlohmann::ordered_json::parse(before)), kKeys) << m.cli_name;
    o.tt_search = Cheap();
    EXPECT_EQ(o.ToJson(), before) << m.cli_name;
    o.tt_search.beam_width = 0;  // not validated either: the method has no beam search
    EXPECT_NO_THROW(o.Validate()) << m.cli_name;
  }
}

// One line naming the flag, and no run folder.
void ExpectRejected(const OnlineConfig& c, const std::string& expect) {
  try {
    RunOnline(c);
    ADD_FAILURE() << "accepted; expected: " << expect;
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(expect), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_EQ(what.find("check failed"), std::string::npos) << what;
  }
  EXPECT_FALSE(fs::exists(c.run_dir)) << c.run_dir;
}

TEST(TtSearchTest, BadSettingsAreOneClearLine) {
  const OnlineConfig good = TtRun(Cache::Get().Dir("tt_bad"));
  struct Case {
    int TtSearch::*member;
    int value;
    const char* expect;
  };
  const std::vector<Case> cases = {
      {&TtSearch::beam_width, 0, "beam width 0 is out of range: 1 or more (--tt-beam)"},
      {&TtSearch::expansion, -1, "expansion -1 is out of range: 1 or more (--tt-expansion)"},
      {&TtSearch::horizon, 0, "horizon 0 is out of range: 1 or more (--tt-horizon)"},
      {&TtSearch::context_transitions, -2, "context -2 is out of range: 0 or more, or -1"},
      {&TtSearch::replan_every, 0, "replan every 0 is out of range: 1 to the horizon, 2"},
      {&TtSearch::top_k_state, 0, "top-k 0 is out of range: 1 or more (--tt-top-k)"},
      {&TtSearch::replan_every, 3, "replan every 3 is out of range: 1 to the horizon, 2"},
  };
  for (const Case& k : cases) {
    OnlineConfig c = good;
    c.tt_search.*k.member = k.value;
    ExpectRejected(c, k.expect);
  }
  // the model's window (6 transitions here) is known once the planner is loaded
  OnlineConfig c = good;
  c.tt_search.context_transitions = 3;
  c.tt_search.horizon = 3;
  ExpectRejected(c,
                 "AF-Guide[TT]: context 3 + horizon 3 + 1 = 7 transitions do not fit the "
                 "maze2d-umaze tt planner's model's window of 6: context + horizon at most 5, or "
                 "context -1 for what the window allows (--tt-context, --tt-horizon)");
  c.tt_search.context_transitions = -1;
  c.tt_search.horizon = 6;
  ExpectRejected(c,
                 "horizon 6 does not fit the maze2d-umaze tt planner's model's window of 6 "
                 "transitions (horizon + 1): 1 to 5 (--tt-horizon)");
  c.tt_search.horizon = 5;  // what the window allows: no past transitions
  c.tt_search.replan_every = 1;
  EXPECT_EQ(RunOnline(c).env_steps, 200);
}

// The settings reach the planner: the same ones give the same guiding rewards, other ones
// other rewards.
TEST(TtSearchTest, SettingsReachThePlanner) {
  auto guide_rewards = [](const std::string& name, const TtSearch& s) {
    OnlineConfig c = TtRun(Cache::Get().Dir(name));
    c.tt_search = s;
    RunOnline(c);
    std::vector<double> r;
    for (const auto& [step, metric, value] : Values(c.run_dir))
      if (metric == kTrainGuideReward) r.push_back(value);
    EXPECT_EQ(r.size(), 1u) << name;
    return r;
  };
  const std::vector<double> cheap = guide_rewards("tt_cheap", Cheap());
  EXPECT_EQ(guide_rewards("tt_cheap_again", Cheap()), cheap);
  TtSearch s = Cheap();
  s.beam_width = 2;
  EXPECT_NE(guide_rewards("tt_beam2", s), cheap);
  s = Cheap();
  s.replan_every = 1;
  EXPECT_NE(guide_rewards("tt_replan1", s), cheap);
  s = Cheap();
  s.horizon = 1;
  s.replan_every = 1;
  EXPECT_NE(guide_rewards("tt_horizon1", s), cheap);
}

// A run resumed with the same search continues bitwise; another search is a config mismatch, and
// so is a folder from before config.json recorded the search.
TEST(TtSearchTest, ResumeNeedsTheSameSearch) {
  auto run = [](const std::string& dir) {
    OnlineConfig c = TtRun(dir);
    c.total_steps = 400;
    return c;
  };
  const std::string a = Cache::Get().Dir("tt_whole"), b = Cache::Get().Dir("tt_resumed");
  RunOnline(run(a));
  OnlineConfig crash = run(b);
  crash.on_step = [](int64_t step) {
    if (step == 300) throw std::runtime_error("simulated crash");
  };
  EXPECT_THROW(RunOnline(crash), std::runtime_error);
  ASSERT_EQ(ReadFile(b + "/checkpoint/LATEST"), "200");

  OnlineConfig other = run(b);
  other.tt_search.beam_width = 8;
  try {
    RunOnline(other);
    ADD_FAILURE() << "another search resumed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("holds a run with a different config"), std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(RunOnline(run(b)).resumed);
  EXPECT_EQ(Values(a), Values(b));

  // a folder written before the field existed
  std::string cfg = ReadFile(b + "/config.json");
  auto j = nlohmann::ordered_json::parse(cfg);
  j.erase("tt_search");
  WriteFileAtomic(b + "/config.json", j.dump(2) + "\n");
  try {
    RunOnline(run(b));
    ADD_FAILURE() << "a folder without tt_search resumed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("from before its search settings were recorded"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace afb::online
