// afbench run --task T: the whole pipeline for one task (dataset, pretraining, online runs,
// report). Until the online loop lands it validates its arguments and says so.
#include <string>

#include "suite/cli/commands.h"
#include "suite/core/error.h"
#include "suite/tasks.h"

namespace afb::cli {

void AddRunCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "run", "Run one task end to end: dataset, planner pretraining, online runs, report");
  auto task = std::make_shared<std::string>();
  cmd->add_option("--task", *task, "Task name (see `afbench list`)")->required();
  cmd->callback([task] {
    const TaskSpec& t = FindTask(*task);
    Fail("`afbench run --task {}` is not built yet: it needs the planners and guided methods "
         "(issues 6-7); for now `afbench train --task {} --method sac` runs one SAC seed",
         t.name, t.name);
  });
}

}  // namespace afb::cli
