#include "datasets/tasks.h"

#include <fmt/format.h>

#include "core/error.h"

namespace afb {
namespace {

// Reference scores (D4RL infos.py): v2 locomotion, maze2d sparse v1, antmaze 0/1.
constexpr double kCheetahMin = -280.178953, kCheetahMax = 12135.0;
constexpr double kHopperMin = -20.272305, kHopperMax = 3234.3;
constexpr double kWalkerMin = 1.629008, kWalkerMax = 4592.3;

std::vector<TaskSpec> MakeTasks() {
  std::vector<TaskSpec> t;
  struct Loco {
    const char* env;
    double rtg, lo, hi;
  };
  const Loco locos[] = {{"halfcheetah", 6000, kCheetahMin, kCheetahMax},
                        {"hopper", 3600, kHopperMin, kHopperMax},
                        {"walker2d", 5000, kWalkerMin, kWalkerMax}};
  for (const Loco& l : locos) {
    for (const char* ds : {"medium", "medium-replay", "medium-expert"}) {
      TaskSpec s;
      s.name = fmt::format("{}-{}", l.env, ds);
      s.d4rl_id = s.name + "-v2";
      s.env = l.env;
      s.family = "locomotion";
      s.dataset = ds;
      // D4RL's gym_mujoco_v2 files: halfcheetah_medium_replay-v2.hdf5 etc.
      std::string file = fmt::format("{}_{}-v2.hdf5", l.env, ds);
      for (size_t i = std::string(l.env).size() + 1; i < file.size(); ++i)
        if (file[i] == '-' && file.compare(i, 3, "-v2") != 0) file[i] = '_';
      s.d4rl_file = file;
      s.rtg_target = l.rtg;
      s.rtg_scale = 1000;
      s.ref_min = l.lo;
      s.ref_max = l.hi;
      t.push_back(s);
    }
  }
  struct Maze {
    const char* size;
    double rtg, scale, lo, hi;
    bool in_paper;
  };
  const Maze mazes[] = {{"umaze", 150, 100, 23.85, 161.86, false},
                        {"medium", 5000, 50, 13.13, 277.39, true},
                        {"large", 5000, 50, 6.7, 273.99, true}};
  for (const Maze& m : mazes) {
    TaskSpec s;
    s.name = fmt::format("maze2d-{}", m.size);
    s.d4rl_id = s.name + "-v1";
    s.env = s.name;
    s.family = "maze2d";
    s.dataset = "maze2d";
    s.d4rl_file = fmt::format("maze2d-{}-sparse-v1.hdf5", m.size);
    s.rtg_target = m.rtg;
    s.rtg_scale = m.scale;
    s.ref_min = m.lo;
    s.ref_max = m.hi;
    s.planner_blocks = 1;
    s.in_paper = m.in_paper;
    t.push_back(s);
  }
  struct Ant {
    const char* name;
    const char* env;
    const char* dataset;
    const char* file;
    bool in_paper;
  };
  // D4RL antmaze v0 files (ant_maze_new folder on D4RL's server; v2 files add "_fixed").
  const Ant ants[] = {
      {"antmaze-umaze", "antmaze-umaze", "antmaze-umaze",
       "Ant_maze_u-maze_noisy_multistart_False_multigoal_False_sparse.hdf5", true},
      {"antmaze-umaze-diverse", "antmaze-umaze", "antmaze-diverse",
       "Ant_maze_u-maze_noisy_multistart_True_multigoal_True_sparse.hdf5", true},
      {"antmaze-medium-play", "antmaze-medium", "antmaze-play",
       "Ant_maze_big-maze_noisy_multistart_True_multigoal_False_sparse.hdf5", false},
      {"antmaze-medium-diverse", "antmaze-medium", "antmaze-diverse",
       "Ant_maze_big-maze_noisy_multistart_True_multigoal_True_sparse.hdf5", false},
      {"antmaze-large-play", "antmaze-large", "antmaze-play",
       "Ant_maze_hardest-maze_noisy_multistart_True_multigoal_False_sparse.hdf5", false},
      {"antmaze-large-diverse", "antmaze-large", "antmaze-diverse",
       "Ant_maze_hardest-maze_noisy_multistart_True_multigoal_True_sparse.hdf5", false},
  };
  for (const Ant& a : ants) {
    TaskSpec s;
    s.name = a.name;
    s.d4rl_id = s.name + "-v0";
    s.env = a.env;
    s.family = "antmaze";
    s.dataset = a.dataset;
    s.d4rl_file = a.file;
    s.rtg_target = 1;
    s.rtg_scale = 1;
    s.ref_min = 0;
    s.ref_max = 1;
    s.in_paper = a.in_paper;
    t.push_back(s);
  }
  return t;
}

}  // namespace

const std::vector<TaskSpec>& AllTasks() {
  static const std::vector<TaskSpec> tasks = MakeTasks();
  return tasks;
}

const TaskSpec& FindTask(const std::string& name) {
  for (const TaskSpec& t : AllTasks()) {
    if (t.name == name || t.d4rl_id == name) return t;
  }
  std::string known;
  for (const TaskSpec& t : AllTasks()) known += (known.empty() ? "" : ", ") + t.name;
  Fail("unknown task '{}'; known tasks: {}", name, known);
}

TaskSpec EnvTask(const std::string& env) {
  TaskSpec s;
  s.name = env;
  s.env = env;
  s.ref_min = s.ref_max = 0;
  for (const TaskSpec& t : AllTasks())
    if (t.env == env) {
      s.family = t.family;
      if (t.scored()) {
        s.ref_min = t.ref_min;
        s.ref_max = t.ref_max;
      }
      break;
    }
  return s;
}

double NormalizedScore(const TaskSpec& task, double episode_return) {
  return 100.0 * (episode_return - task.ref_min) / (task.ref_max - task.ref_min);
}

}  // namespace afb
