// The Action-Free D4RL task registry: one explicit list (tasks.cc), no static-init magic.
//
// A task is a dataset on an env: "halfcheetah-medium" = env "halfcheetah" + the medium data.
// D4RL's versioned names ("halfcheetah-medium-v2", "antmaze-umaze-v0") are accepted as aliases.
#pragma once

#include <string>
#include <vector>

namespace afb {

struct TaskSpec {
  std::string name;       // what users type: "antmaze-umaze"
  std::string d4rl_id;    // D4RL's id: "antmaze-umaze-v0"
  std::string env;        // envs/ registry name: "antmaze-umaze"
  std::string family;     // "locomotion" | "maze2d" | "antmaze"
  std::string dataset;    // recipe: "medium" | "medium-replay" | "medium-expert" | "maze2d" |
                          // "antmaze-play" | "antmaze-diverse" | "antmaze-umaze"
  std::string d4rl_file;  // D4RL's file name for this dataset (cache and ~/.d4rl lookup)
  double rtg_target = 0;  // AFDT return-to-go at episode start (facts.md §1.3)
  double rtg_scale = 1;   // AFDT return-to-go scale
  double ref_min = 0;     // D4RL normalised-score reference (facts.md §2.4)
  double ref_max = 1;
  int planner_blocks = 3;  // AFDT transformer blocks (1 for maze2d)
  bool in_paper = true;    // one of the paper's Action-Free D4RL tasks

  bool has_dataset() const { return !d4rl_file.empty(); }
  bool scored() const { return ref_max > ref_min; }  // has D4RL score references
};

// All registered tasks, in the paper's order.
const std::vector<TaskSpec>& AllTasks();
// Looks a task up by name or D4RL alias; throws afb::Error listing the known names.
const TaskSpec& FindTask(const std::string& name_or_alias);
// An env on its own, as the task of a run that uses no dataset (SAC on "hopper"): name and env
// are the env's name, family and score references those of the env's first registered task
// (the locomotion tasks of one env share them); an env no task uses has no score. No dataset.
TaskSpec EnvTask(const std::string& env);
// D4RL normalised score ×100 (the task must be scored()).
double NormalizedScore(const TaskSpec& task, double episode_return);

}  // namespace afb
