// afbench: the command-line entry point. The error contract (README "Errors"): bad input is one
// line `afbench: error: <what> (<file or flag>)` on stderr and exit 1; a broken invariant of
// afbench's own is `afbench: internal error: ...` and exit 2; a run stopped by SIGTERM/SIGINT
// after writing its checkpoint is `afbench: interrupted: ...` and exit 3.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>

#include "core/error.h"
#include "core/malloc_config.h"
#include "suite/cli/commands.h"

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
  afb::cli::AddPlannerCommand(app);
  afb::cli::AddBehaviorCommand(app);
  afb::cli::AddBenchCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --version
    return app.exit(e);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // a command that printed its own lines (dataset validate)
  } catch (const CLI::ParseError& e) {
    // one line, exit 1, like every other bad input
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    const std::string sub = argc > 1 && argv[1][0] != '-' ? std::string(argv[1]) + " " : "";
    std::fprintf(stderr, "afbench: error: %s (afbench %s--help lists the options)\n", what.c_str(),
                 sub.c_str());
    return 1;
  } catch (const afb::InternalError& e) {
    std::fprintf(stderr, "afbench: internal error: %s\n", e.what());
    return 2;
  } catch (const afb::Interrupted& e) {
    std::fprintf(stderr, "afbench: interrupted: %s\n", e.what());
    return afb::kExitInterrupted;
  } catch (const afb::Error& e) {
    std::fprintf(stderr, "afbench: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "afbench: internal error: %s\n", e.what());
    return 2;
  }
  return 0;
}
