// suite/runner.h without child processes: AF-Guide[TT]'s search through a cell (the --tt-*
// flags, the train command line, the run-folder check).
#include "suite/runner.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"

namespace afb::runner {
namespace {

namespace fs = std::filesystem;

TEST(RunnerTtTest, PresetsGiveTheirSearchAndFlagsGoOverIt) {
  const TtSearch paper = FindPreset("paper").tt_search;
  EXPECT_EQ(paper, TtSearch{});
  EXPECT_EQ(paper.Describe(), "beam 32 x 2, horizon 5, context max, replan every 1, top-k 10");
  for (const char* name : {"smoke", "quick"})
    EXPECT_EQ(FindPreset(name).tt_search.Describe(),
              "beam 4 x 1, horizon 2, context 2, replan every 2, top-k 10, fp16 weights")
        << name;
  TtFlags flags;
  flags.values[6] = 8;  // --tt-weight-bits
  EXPECT_THROW(flags.Resolve(paper), Error) << "weight bits other than 32 or 16";
  flags.values[6] = 16;
  EXPECT_EQ(flags.Resolve(paper).weights, nn::WeightFormat::kFp16);
  flags = TtFlags();
  EXPECT_FALSE(flags.Any());
  EXPECT_EQ(flags.Resolve(paper), paper);
  flags.values[0] = 8;   // --tt-beam
  flags.values[3] = -1;  // --tt-context
  EXPECT_EQ(flags.First(), "--tt-beam");
  const TtSearch s = flags.Resolve(FindPreset("smoke").tt_search);
  EXPECT_EQ(s.beam_width, 8);
  EXPECT_EQ(s.context_transitions, -1);
  EXPECT_EQ(s.horizon, 2);
  std::vector<std::string> argv;
  AppendSelectionFlags(&argv, "af-guide-tt", "", false, "smoke", 0, flags);
  EXPECT_EQ(argv, (std::vector<std::string>{"--methods", "af-guide-tt", "--preset", "smoke",
                                            "--tt-beam", "8", "--tt-context", "-1"}));
  // given without af-guide-tt among the methods: an error saying how to include it
  try {
    flags.CheckUsed({&online::FindMethod("sac"), &online::FindMethod("af-guide")});
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--tt-beam sets AF-Guide[TT]'s beam search, but "
                                         "af-guide-tt is not among the methods"),
              std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(flags.CheckUsed({&online::FindMethod("af-guide-tt")}));
  flags.values[2] = 1;  // --tt-horizon 1 under replan every 2: rejected
  EXPECT_THROW(flags.Resolve(FindPreset("smoke").tt_search), Error);
}

// The cell's config.json is its run: the parent writes it, the train child gets only the folder.
TEST(RunnerTtTest, TrainCommandAndFolderCheckCarryTheSearch) {
  const fs::path root = fs::temp_directory_path() / ("afb_runner_tt_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const TaskSpec& task = FindTask("maze2d-umaze");
  const Preset& smoke = FindPreset("smoke");
  CellSpec tt = MakeCell(task, online::FindMethod("af-guide-tt"), 0, smoke, 0, root.string());
  EXPECT_EQ(tt.tt_search, smoke.tt_search);
  tt.tt_search.beam_width = 6;
  tt.train_settings = {{"batch-size", "64"}};
  const online::OnlineConfig config = CellConfig(tt, "abc");
  EXPECT_EQ(config.tt_search, tt.tt_search);
  EXPECT_EQ(config.preset, "smoke");
  EXPECT_EQ(config.method, "af-guide-tt");
  EXPECT_EQ(config.batch_size, 64);
  EXPECT_EQ(config.planner_updates, smoke.planner_updates);
  EXPECT_EQ(config.total_steps, tt.total_steps);
  const std::vector<std::string> argv = TrainArgv(tt, 2, "abc", "/bin/afbench");
  const std::vector<std::string> want = {"/bin/afbench", "train", "--run-dir",  tt.dir,
                                         "--threads",    "2",     "--progress", "never",
                                         "--commit",     "abc"};
  EXPECT_EQ(argv, want);

  // the run folder: the same run is this cell's, another search or none is not
  MakeDirs(tt.dir);
  WriteFileAtomic(tt.dir + "/config.json", config.ToJson());
  EXPECT_EQ(InspectRunFolder(tt).state, FolderCheck::State::kPartial);
  CellSpec other = tt;
  other.tt_search.horizon = 3;
  FolderCheck check = InspectRunFolder(other);
  EXPECT_EQ(check.state, FolderCheck::State::kDifferent);
  EXPECT_NE(check.differs.find("tt_search"), std::string::npos) << check.differs;
  EXPECT_NE(check.differs.find("\"horizon\":3"), std::string::npos) << check.differs;
  other = tt;
  other.train_settings = {};
  check = InspectRunFolder(other);
  EXPECT_EQ(check.state, FolderCheck::State::kDifferent);
  EXPECT_NE(check.differs.find("batch_size 64 (this run: 256)"), std::string::npos)
      << check.differs;
  nlohmann::json old = nlohmann::json::parse(config.ToJson());
  old.erase("tt_search");
  WriteFileAtomic(tt.dir + "/config.json", old.dump(2));
  check = InspectRunFolder(tt);
  EXPECT_EQ(check.state, FolderCheck::State::kDifferent);
  EXPECT_NE(check.differs.find("before its search settings were recorded"), std::string::npos)
      << check.differs;
  old = nlohmann::json::parse(config.ToJson());
  old["reward_scale"] = 2;  // a key this build does not know: another version's file
  WriteFileAtomic(tt.dir + "/config.json", old.dump(2));
  check = InspectRunFolder(tt);
  EXPECT_NE(check.differs.find("key 'reward_scale' is not one this afbench"), std::string::npos)
      << check.differs;
  fs::remove_all(root);
}

}  // namespace
}  // namespace afb::runner
