#include "datasets/tasks.h"

#include <gtest/gtest.h>

#include <set>

#include "core/error.h"

namespace afb {
namespace {

TEST(TasksTest, PaperTasksAreRegisteredWithD4rlAliases) {
  for (const char* name :
       {"halfcheetah-medium", "halfcheetah-medium-replay", "halfcheetah-medium-expert",
        "hopper-medium", "hopper-medium-replay", "hopper-medium-expert", "walker2d-medium",
        "walker2d-medium-replay", "walker2d-medium-expert", "maze2d-medium", "maze2d-large",
        "antmaze-umaze", "antmaze-umaze-diverse"}) {
    const TaskSpec& t = FindTask(name);
    EXPECT_TRUE(t.in_paper) << name;
    EXPECT_EQ(&FindTask(t.d4rl_id), &t) << name;
  }
  EXPECT_EQ(FindTask("halfcheetah-medium-v2").name, "halfcheetah-medium");
  EXPECT_EQ(FindTask("antmaze-umaze-v0").name, "antmaze-umaze");
}

TEST(TasksTest, NamesAreUniqueAndFactsMatchTheReference) {
  std::set<std::string> names;
  for (const TaskSpec& t : AllTasks()) EXPECT_TRUE(names.insert(t.name).second) << t.name;
  EXPECT_EQ(FindTask("walker2d-medium-replay").d4rl_file, "walker2d_medium_replay-v2.hdf5");
  EXPECT_EQ(FindTask("maze2d-large").d4rl_file, "maze2d-large-sparse-v1.hdf5");
  EXPECT_EQ(FindTask("maze2d-large").planner_blocks, 1);
  EXPECT_EQ(FindTask("maze2d-medium").rtg_scale, 50);
  EXPECT_EQ(FindTask("hopper-medium").rtg_target, 3600);
  EXPECT_EQ(FindTask("antmaze-umaze-diverse").env, "antmaze-umaze");
}

TEST(TasksTest, NormalizedScoreUsesD4rlReferences) {
  const TaskSpec& hopper = FindTask("hopper-medium");
  EXPECT_NEAR(NormalizedScore(hopper, -20.272305), 0.0, 1e-9);
  EXPECT_NEAR(NormalizedScore(hopper, 3234.3), 100.0, 1e-9);
  EXPECT_NEAR(NormalizedScore(FindTask("antmaze-umaze"), 0.7), 70.0, 1e-9);
}

TEST(TasksTest, UnknownTaskListsKnownOnes) {
  try {
    FindTask("hopper-random");
    FAIL();
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("unknown task 'hopper-random'"), std::string::npos) << what;
    EXPECT_NE(what.find("antmaze-umaze-diverse"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace afb
