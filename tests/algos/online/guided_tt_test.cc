// AF-Guide[TT] end to end in the online loop on maze2d-umaze and hopper-medium, with a tiny AFTT
// planner pretrained here. Beam-search planning (beam 32, horizon 5, 4 layers) costs ~0.1-0.25 s
// per step batch on this CPU, so this check has the long label.
#include <gtest/gtest.h>

#include "tests/algos/online/guided_fixture.h"

namespace afb::online {
namespace {

using namespace ::afb::online::testing;  // NOLINT: the fixture's helpers

TEST(GuidedTtTest, AfGuideTtRunsEndToEndOnMaze) { ExpectSmokeRun("maze2d-umaze", "af-guide-tt"); }

TEST(GuidedTtTest, AfGuideTtRunsEndToEndOnLocomotion) {
  ExpectSmokeRun("hopper-medium", "af-guide-tt");
}

}  // namespace
}  // namespace afb::online
