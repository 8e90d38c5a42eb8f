// The five compared methods are one online loop with three switches (ARCHITECTURE.md):
// which planner guides, how the guiding reward is used, and the weight β.
#pragma once

#include <string>
#include <vector>

#include "algos/sac/sac.h"

namespace afb::online {

enum class PlannerKind { kNone, kAfdt, kImitation, kTrajectory };

struct MethodSpec {
  std::string cli_name;     // what users type: "af-guide-sac"
  std::string report_name;  // how the paper writes it: "AF-Guide[SAC]"
  PlannerKind planner = PlannerKind::kNone;
  sac::GuideMode guide = sac::GuideMode::kNone;
  double beta = 0.0;
};

// sac, af-guide, af-guide-sac, af-guide-imi, af-guide-tt, in the paper's order.
const std::vector<MethodSpec>& AllMethods();
// By CLI name or report name; throws afb::Error listing the known names.
const MethodSpec& FindMethod(const std::string& name);
const char* PlannerName(PlannerKind kind);  // "none" | "afdt" | "imi" | "tt"

}  // namespace afb::online
