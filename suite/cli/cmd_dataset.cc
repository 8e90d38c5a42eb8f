// afbench dataset: inspect, validate and import D4RL-layout dataset files.
//
//   afbench dataset info FILE [--task T]       keys, shapes, dtypes, episodes, returns, score
//   afbench dataset validate FILE [--task T]   every problem on its own line; exit 1 if any
//   afbench dataset import FILE --task T       validate, then register in the dataset cache
//   afbench dataset make --task T              generate by the D4RL recipe (maze2d so far)
//
// The dataset layer takes plain numbers; this file maps a task to them (dims from the task's
// env, D4RL score references from the task registry).
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "core/error.h"
#include "core/timer.h"
#include "datagen/antmaze_recipe.h"
#include "datagen/dataset_report.h"
#include "datagen/locomotion_recipe.h"
#include "datagen/maze2d_recipe.h"
#include "datasets/cache.h"
#include "datasets/inspect.h"
#include "datasets/offline_dataset.h"
#include "datasets/replay_check.h"
#include "datasets/tasks.h"
#include "envs/env_spec.h"
#include "suite/cli/commands.h"

namespace afb::cli {
namespace {

// The task named on the command line, else the one the file records, else none.
const TaskSpec* ResolveTask(const std::string& flag, const std::string& recorded) {
  if (!flag.empty()) return &FindTask(flag);  // an unknown --task is an error
  if (recorded.empty()) return nullptr;
  for (const TaskSpec& t : AllTasks())
    if (t.name == recorded || t.d4rl_id == recorded) return &t;
  return nullptr;  // a recorded name we do not know only loses the score
}

// What the task's env requires of a dataset file.
data::DatasetExpectations ExpectationsFor(const TaskSpec& task) {
  const envs::EnvSpec env = envs::MakeEnvSpec(task.env);
  data::DatasetExpectations e;
  e.obs_dim = env.obs_dim;
  e.act_dim = env.act_dim;
  e.nq = env.nq;
  e.nv = env.nv;
  e.goal_dim = env.has_goal ? 2 : 0;
  return e;
}

struct DatasetArgs {
  std::string file;
  std::string task;
  bool link = false;
  bool force = false;  // import over an existing cached file
  int replay_rows = 500;
};

void RunInfo(const DatasetArgs& args) {
  const data::DatasetSummary summary = data::SummarizeDatasetFile(args.file);
  const TaskSpec* task = ResolveTask(args.task, summary.task);
  fmt::print("{}", data::FormatSummary(summary, task));
}

void RunValidate(const DatasetArgs& args) {
  // Dims come from the task (flag, else recorded in the file); without one they are unchecked.
  std::string recorded;
  if (args.task.empty()) {
    try {
      data::ReadOptions light;  // flags and metadata only
      light.observations = light.actions = light.next_observations = light.infos = false;
      recorded = data::RecordedTask(args.file, data::ReadDataset(args.file, light).metadata);
    } catch (const Error&) {
      // the validation below reports why the file is unreadable
    }
  }
  const TaskSpec* task = ResolveTask(args.task, recorded);
  const data::DatasetExpectations expect =
      task ? ExpectationsFor(*task) : data::DatasetExpectations{};
  // With a task, rows of infos/qpos, infos/qvel are replayed through its env.
  data::DatasetCheck replay;
  if (task && args.replay_rows > 0) replay = data::MakeReplayCheck(task->env, args.replay_rows);
  const data::ValidationReport report = data::ValidateDatasetFile(args.file, expect, replay);

  // Notes on stdout; one line per problem on stderr; exit 1 if there is any.
  if (task)
    fmt::print("task: {} (env {})\n", task->name, task->env);
  else
    fmt::print("task: unknown (dims not checked; pass --task)\n");
  for (const std::string& note : report.notes) fmt::print("{}\n", note);
  if (report.ok()) {
    fmt::print("ok: {}\n", args.file);
    return;
  }
  std::fflush(stdout);
  for (const std::string& problem : report.problems)
    std::fprintf(stderr, "afbench: error: %s\n", problem.c_str());
  throw CLI::RuntimeError(1);
}

void RunImport(const DatasetArgs& args) {
  const TaskSpec& task = FindTask(args.task);
  // Replacing a cached dataset changes what every planner and run of the task trained on.
  const std::string dest =
      (std::filesystem::path(data::DatasetCacheDir()) / task.d4rl_file).string();
  std::error_code ec;
  if (!args.force && std::filesystem::exists(dest, ec) &&
      !std::filesystem::equivalent(args.file, dest, ec))
    Fail(
        "{} exists; pass --force to replace it (runs and planners made from it will then refuse "
        "to resume) ({})",
        dest, args.file);
  const data::ImportResult r =
      data::ImportDataset(args.file, task.name, task.d4rl_file, ExpectationsFor(task),
                          args.link ? data::ImportMode::kSymlink : data::ImportMode::kCopy);
  fmt::print("imported {} for task {}: {} ({} transitions, {} trajectories, hash {})\n", args.file,
             task.name, r.path, r.size, r.num_trajectories, r.content_hash);
}

struct MakeArgs {
  std::string task, out;
  int64_t size = 0;
  uint64_t seed = 0;
  int num_envs = 64;
  int threads = 1;
  bool noisy = false, force = false;
  bool deterministic_policy = false;   // antmaze: tanh(mean) instead of sampled actions
  bool one_target = false;             // antmaze: one target per episode
  double reach_radius = 1.0;           // antmaze pass-through: new target within this
  std::string behavior_dir, work_dir;  // locomotion: policies; medium-replay regeneration
};

// Locomotion tasks: D4RL's MuJoCo recipe with the committed behavior policies.
void RunMakeLocomotion(const TaskSpec& task, const MakeArgs& args) {
  const std::string out =
      args.out.empty() ? data::DatasetCacheDir() + "/" + task.d4rl_file : args.out;
  if (!args.force && std::filesystem::exists(out))
    Fail("{} exists; pass --force to regenerate it", out);
  data::LocomotionRecipe recipe;
  recipe.task = task;
  recipe.size = args.size;
  recipe.seed = args.seed;
  recipe.num_envs = args.num_envs;
  recipe.threads = args.threads;
  recipe.behavior_dir = args.behavior_dir;
  recipe.work_dir = args.work_dir;
  Stopwatch watch;
  data::OfflineDataset d = data::MakeLocomotionDataset(recipe);
  const double gen_s = watch.Seconds();
  d.metadata["afbench/generate_seconds"] = gen_s;
  d.metadata["afbench/threads"] = int64_t(args.threads);
  data::WriteDataset(out, d);
  fmt::print("wrote {}: {} transitions (generated in {:.1f} s, written in {:.1f} s)\n", out, d.size,
             gen_s, watch.Seconds() - gen_s);
}

// antmaze tasks: D4RL's antmaze recipe driving the committed ant-goal reacher (always with
// D4RL's N(0, 0.2^2) action noise; --noisy is maze2d's).
void RunMakeAntMaze(const TaskSpec& task, const MakeArgs& args) {
  const std::string out =
      args.out.empty() ? data::DatasetCacheDir() + "/" + task.d4rl_file : args.out;
  if (!args.force && std::filesystem::exists(out))
    Fail("{} exists; pass --force to regenerate it", out);
  data::AntMazeRecipe recipe;
  recipe.task = task;
  recipe.size = args.size;
  recipe.seed = args.seed;
  recipe.num_envs = args.num_envs;
  recipe.threads = args.threads;
  if (!args.behavior_dir.empty()) recipe.policy = args.behavior_dir + "/ant-goal/reacher.policy";
  recipe.deterministic = args.deterministic_policy;
  recipe.reach_radius = args.reach_radius;
  if (args.one_target) recipe.after_reach = data::AntMazeRecipe::AfterReach::kOneTarget;
  data::AntMazeStats st;
  data::OfflineDataset d = data::MakeAntMazeDataset(recipe, &st);
  d.metadata["afbench/generate_seconds"] = st.seconds;
  d.metadata["afbench/threads"] = int64_t(args.threads);
  Stopwatch watch;
  data::WriteDataset(out, d);
  fmt::print(
      "wrote {}: {} transitions, {} episodes; the ant reached its first target in {} ({:.1f}%), "
      "{} targets in all, visited the eval goal in {}; return {:.2f} +- {:.2f} (generated in "
      "{:.1f} s, written in {:.1f} s)\n",
      out, d.size, st.episodes, st.reached_target, 100.0 * st.reached_target / st.episodes,
      st.targets_reached, st.episodes_with_reward, st.mean_return, st.std_return, st.seconds,
      watch.Seconds());
}

void RunMake(const MakeArgs& args) {
  const TaskSpec& task = FindTask(args.task);
  if (task.family == "locomotion") return RunMakeLocomotion(task, args);
  if (task.family == "antmaze") return RunMakeAntMaze(task, args);
  if (task.family != "maze2d")
    Fail(
        "`dataset make` has no recipe for {}; import a real D4RL file with `afbench dataset "
        "import FILE --task {}`",
        task.name, task.name);
  const std::string out =
      args.out.empty() ? data::DatasetCacheDir() + "/" + task.d4rl_file : args.out;
  if (!args.force && std::filesystem::exists(out))
    Fail("{} exists; pass --force to regenerate it", out);
  data::Maze2dRecipe recipe;
  recipe.task = task;
  recipe.size = args.size;
  recipe.seed = args.seed;
  recipe.num_envs = args.num_envs;
  recipe.threads = args.threads;
  recipe.noisy = args.noisy;
  Stopwatch watch;
  const data::OfflineDataset d = data::MakeMaze2dDataset(recipe);
  const double gen_s = watch.Seconds();
  data::WriteDataset(out, d);
  fmt::print("wrote {}: {} transitions (generated in {:.1f} s, written in {:.1f} s)\n", out, d.size,
             gen_s, watch.Seconds() - gen_s);
}

}  // namespace

void AddDatasetCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("dataset", "Inspect, validate and import dataset files");
  cmd->require_subcommand(1);
  auto args = std::make_shared<DatasetArgs>();

  CLI::App* info = cmd->add_subcommand("info", "Keys, shapes, dtypes, episodes, returns, score");
  info->add_option("FILE", args->file, "HDF5 dataset file")->required();
  info->add_option("--task", args->task, "Task for the normalised score (default: recorded)");
  info->callback([args] { RunInfo(*args); });

  CLI::App* validate =
      cmd->add_subcommand("validate", "Check a file; one line per problem, exit 1 if any");
  validate->add_option("FILE", args->file, "HDF5 dataset file")->required();
  validate->add_option("--task", args->task, "Task whose env dims to check (default: recorded)");
  validate
      ->add_option("--replay-rows", args->replay_rows,
                   "Rows of infos/qpos, infos/qvel to replay through the env (0: none)")
      ->capture_default_str();
  validate->callback([args] { RunValidate(*args); });

  CLI::App* import =
      cmd->add_subcommand("import", "Validate a real D4RL file and register it in the cache");
  import->add_option("FILE", args->file, "D4RL HDF5 file")->required();
  import->add_option("--task", args->task, "Task the file is for")->required();
  import->add_flag("--link", args->link, "Symlink instead of copying");
  import->add_flag("--force", args->force, "Replace a file already in the cache");
  import->callback([args] { RunImport(*args);
});

auto make = std::make_shared<MakeArgs>();
CLI::App* mk = cmd->add_subcommand("make", "Generate a task's dataset by the D4RL recipe");
mk->add_option("--task", make->task,
               "Task (maze2d-*, antmaze-*, "
               "{halfcheetah,hopper,walker2d}-{medium,medium-replay,medium-expert})")
    ->required();
mk->add_option("--size", make->size, "Transitions (default: D4RL's size)")
    ->check(IntRange(1, 100000000));
mk->add_option("--seed", make->seed, "Generation seed")->capture_default_str();
mk->add_option("--num-envs", make->num_envs, "Parallel trajectories")
    ->check(IntRange(1, 4096))
    ->capture_default_str();
mk->add_option("--threads", make->threads,
               "Env threads (0: all cores; 1 is fastest for maze2d, see reports/bench)")
    ->check(IntRange(0, 1024))
    ->capture_default_str();
mk->add_flag("--noisy", make->noisy, "D4RL's --noisy: Gaussian action noise (sd 0.5)");
mk->add_option("--out", make->out, "Output file (default: the dataset cache, D4RL's name)");
mk->add_flag("--force", make->force, "Replace an existing file");
mk->add_flag("--deterministic-policy", make->deterministic_policy,
             "antmaze: the goal reacher's tanh(mean) actions (default: sampled, as D4RL)");
mk->add_option("--reach-radius", make->reach_radius,
               "antmaze: distance to its target at which the ant is given the next one (m)")
    ->check(CLI::Range(0.1, 4.0))
    ->capture_default_str();
mk->add_flag("--one-target", make->one_target,
             "antmaze: keep one target per episode (default: a new target on any open cell each "
             "time the ant reaches one, so that it passes through the goal as D4RL's ant does)");
mk->add_option("--behavior-dir", make->behavior_dir,
               "Locomotion: folder of <env>/medium.policy, expert.policy (default: "
               "$AFBENCH_BEHAVIOR, else datasets/behavior)");
mk->add_option("--work-dir", make->work_dir,
               "Locomotion medium-replay: where the training rerun goes (default: the cache)");

auto report = std::make_shared<data::DatasetsReportOptions>();
CLI::App* rep = cmd->add_subcommand(
    "report", "Markdown table of every generated dataset beside D4RL's figures");
rep->add_option("--out", report->out, "Markdown file (default: stdout)");
rep->add_option("--tasks", report->tasks,
                "Tasks (default: every locomotion, maze2d and antmaze task)");
rep->callback([report] { data::WriteDatasetsReport(*report); });
mk->callback([make] { RunMake(*make); });
}  // namespace afb::cli

}  // namespace afb::cli
