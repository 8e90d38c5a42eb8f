// Each afbench subcommand registers itself on the app through one function; main() lists them.
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdint>
#include <string>

#include "core/error.h"

namespace afb::runner {
struct TtFlags;
}

namespace afb::cli {

void AddListCommand(CLI::App& app);
void AddRunCommand(CLI::App& app);
void AddSweepCommand(CLI::App& app);
void AddDatasetCommand(CLI::App& app);
void AddTrainCommand(CLI::App& app);
void AddReportCommand(CLI::App& app);
void AddPretrainCommand(CLI::App& app);
void AddPlannerCommand(CLI::App& app);
// `afbench planner eval`, under the planner command.
void AddPlannerEvalCommand(CLI::App* planner_cmd);
void AddBehaviorCommand(CLI::App& app);
void AddBenchCommand(CLI::App& app);

// Registers --tt-beam, --tt-expansion, --tt-horizon, --tt-context, --tt-replan-every and
// --tt-top-k (AF-Guide[TT]'s beam search, suite/presets.h) on `cmd`; parsing stores the ones
// given in `flags`. `defaults` ends each help line: where unset values come from.
void AddTtFlags(CLI::App* cmd, runner::TtFlags* flags, const std::string& defaults);

// Flag validators that name the valid range in their message.
// Whole numbers in [lo, hi].
inline CLI::Validator IntRange(int64_t lo, int64_t hi) {
  return CLI::Validator(
      [lo, hi](std::string& s) -> std::string {
        int64_t v = 0;
        size_t used = 0;
        try {
          v = std::stoll(s, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != s.size() || s.empty() || v < lo || v > hi)
          return "'" + s + "' is not a whole number from " + std::to_string(lo) + " to " +
                 std::to_string(hi);
        return {};
      },
      "INT in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}
// --rtg-target (NaN when not given) is the afdt planner's return input: refused for the others.
inline void CheckRtgTargetPlanner(double rtg_target, const std::string& kind) {
  if (!std::isnan(rtg_target) && kind != "afdt")
    Fail("--rtg-target is the afdt planner's return input; the {} planner has none (--planner)",
         kind);
}
// A finite number (no nan, no inf).
inline CLI::Validator FiniteNumber() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        size_t used = 0;
        double v = 0;
        try {
          v = std::stod(s, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != s.size() || s.empty() || !std::isfinite(v))
          return "'" + s + "' is not a finite number";
        return {};
      },
      "FINITE");
}
// A list flag given empty (`--methods ''`) is an error, not the default.
inline CLI::Validator NonEmpty() {
  return CLI::Validator(
      [](std::string& s) -> std::string { return s.empty() ? "an empty list" : ""; }, "");
}

}  // namespace afb::cli
