// afbench: the command-line entry point. Errors become one line on stderr and exit code 1.
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "suite/cli/commands.h"
#include "suite/core/error.h"
#include "suite/core/malloc_config.h"

int main(int argc, char** argv) {
  afb::ConfigureProcess();
  CLI::App app{"afbench " AFB_VERSION
               ": the Action-Free D4RL benchmark suite (AF-Guide, C++, CPU only)"};
  app.set_version_flag("--version", AFB_VERSION);
  app.require_subcommand(1);
  app.fallthrough(false);
  afb::cli::AddListCommand(app);
  afb::cli::AddRunCommand(app);
  afb::cli::AddSweepCommand(app);
  afb::cli::AddDatasetCommand(app);
  afb::cli::AddTrainCommand(app);
  afb::cli::AddReportCommand(app);
  afb::cli::AddPretrainCommand(app);
  afb::cli::AddBehaviorCommand(app);
  afb::cli::AddBenchCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const afb::Error& e) {
    std::fprintf(stderr, "afbench: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "afbench: internal error: %s\n", e.what());
    return 2;
  }
  return 0;
}
