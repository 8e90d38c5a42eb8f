// Each afbench subcommand registers itself on the app through one function; main() lists them.
#pragma once

#include <CLI/CLI.hpp>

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

}  // namespace afb::cli
