// Each afbench subcommand registers itself on the app through one function; main() lists them.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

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
void AddBehaviorCommand(CLI::App& app);
void AddBenchCommand(CLI::App& app);

// Registers --tt-beam, --tt-expansion, --tt-horizon, --tt-context, --tt-replan-every and
// --tt-top-k (AF-Guide[TT]'s beam search, suite/presets.h) on `cmd`; parsing stores the ones
// given in `flags`. `defaults` ends each help line: where unset values come from.
void AddTtFlags(CLI::App* cmd, runner::TtFlags* flags, const std::string& defaults);

}  // namespace afb::cli
