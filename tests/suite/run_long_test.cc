// `afbench run` with every method, AF-Guide[TT] included (its beam-search planning is slow on
// the CPU, so this check has the long label).
#include <gtest/gtest.h>

#include <string>

#include "core/atomic_file.h"
#include "tests/suite/run_sandbox.h"

namespace {

using afb::testing_util::CommandResult;
using afb::testing_util::Sandbox;
using Result = CommandResult;

// Every method including AF-Guide[TT] (slow planning: long label).
TEST(RunCommandLongTest, SmokeRunWithEveryMethod) {
  const Sandbox box("all");
  Result r = box.Cli("dataset make --task maze2d-umaze --size 20000 --num-envs 4");
  ASSERT_EQ(r.code, 0) << r.out;
  r = box.Cli(
      "run --task maze2d-umaze --preset smoke --methods all --steps 500 --seeds 0 "
      "--progress never "
      "--out " +
      box.Out());
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string md = afb::ReadFile(box.Out() + "/maze2d-umaze/report/summary.md");
  for (const char* s : {"| SAC |", "| AF-Guide |", "| AF-Guide[SAC] |", "| AF-Guide[Imi] |",
                        "| AF-Guide[TT] |", "AF-Guide vs AF-Guide[TT]"})
    EXPECT_NE(md.find(s), std::string::npos) << s << "\n" << md;
}

}  // namespace
