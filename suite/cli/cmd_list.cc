// afbench list: the tasks and envs (observation/action dims, episode limits), the methods and the
// budget presets.
#include <fmt/format.h>

#include "algos/online/methods.h"
#include "datasets/tasks.h"
#include "envs/env_spec.h"
#include "suite/cli/commands.h"
#include "suite/presets.h"

namespace afb::cli {

void AddListCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("list", "List tasks, envs, methods and presets");
  cmd->callback([] {
    fmt::print("Tasks (--task; D4RL ids accepted as aliases)\n");
    fmt::print("  {:<26} {:<29} {:<15} {:>4} {:>4} {:>6}  {}\n", "task", "d4rl id", "env", "obs",
               "act", "limit", "paper");
    for (const TaskSpec& t : AllTasks()) {
      const envs::EnvSpec e = envs::MakeEnvSpec(t.env);
      fmt::print("  {:<26} {:<29} {:<15} {:>4} {:>4} {:>6}  {}\n", t.name, t.d4rl_id, t.env,
                 e.obs_dim, e.act_dim, e.max_episode_steps, t.in_paper ? "yes" : "");
    }
    fmt::print("\nEnvs\n");
    fmt::print("  {:<15} {:<11} {:>4} {:>4} {:>6} {:>4} {:>4} {:>7}\n", "env", "family", "obs",
               "act", "limit", "nq", "nv", "dt");
    for (const std::string& name : envs::EnvNames()) {
      const envs::EnvSpec e = envs::MakeEnvSpec(name);
      fmt::print("  {:<15} {:<11} {:>4} {:>4} {:>6} {:>4} {:>4} {:>7.3f}\n", e.name, e.family,
                 e.obs_dim, e.act_dim, e.max_episode_steps, e.nq, e.nv, e.timestep * e.frame_skip);
    }
    fmt::print("\nMethods (--method)\n");
    fmt::print("  {:<14} {:<15} {:<8} {}\n", "method", "in reports", "planner", "guidance");
    for (const online::MethodSpec& m : online::AllMethods())
      fmt::print("  {:<14} {:<15} {:<8} {}\n", m.cli_name, m.report_name,
                 online::PlannerName(m.planner), sac::GuideModeName(m.guide));
    fmt::print(
        "\nPresets (--preset; env steps per run by task family, eval every N env steps, planner "
        "pretraining updates)\n{}",
        PresetTable());
  });
}

}  // namespace afb::cli
