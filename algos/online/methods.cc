#include "algos/online/methods.h"

#include "core/error.h"

namespace afb::online {

const std::vector<MethodSpec>& AllMethods() {
  using sac::GuideMode;
  static const std::vector<MethodSpec> methods = {
      {"sac", "SAC", PlannerKind::kNone, GuideMode::kNone, 0.0},
      {"af-guide", "AF-Guide", PlannerKind::kAfdt, GuideMode::kCritic, 3.0},
      {"af-guide-sac", "AF-Guide[SAC]", PlannerKind::kAfdt, GuideMode::kRewardSum, 3.0},
      {"af-guide-imi", "AF-Guide[Imi]", PlannerKind::kImitation, GuideMode::kCritic, 3.0},
      {"af-guide-tt", "AF-Guide[TT]", PlannerKind::kTrajectory, GuideMode::kCritic, 3.0},
  };
  return methods;
}

const MethodSpec& FindMethod(const std::string& name) {
  for (const MethodSpec& m : AllMethods())
    if (m.cli_name == name || m.report_name == name) return m;
  std::string known;
  for (const MethodSpec& m : AllMethods()) known += (known.empty() ? "" : ", ") + m.cli_name;
  Fail("unknown method '{}'; known methods: {}", name, known);
}

const char* PlannerName(PlannerKind kind) {
  switch (kind) {
    case PlannerKind::kNone:
      return "none";
    case PlannerKind::kAfdt:
      return "afdt";
    case PlannerKind::kImitation:
      return "imi";
    case PlannerKind::kTrajectory:
      return "tt";
  }
  return "?";
}

}  // namespace afb::online
