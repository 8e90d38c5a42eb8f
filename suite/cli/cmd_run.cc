// afbench run --task T: one task's whole comparison.
//
//   1. plan the (method, seed) cells and check their run folders (finished ones are kept,
//      unfinished ones need --resume, anything else --force)
//   2. dataset: found in the cache, or made by `afbench dataset make --task T` (a child process)
//   3. planners: one `afbench pretrain` child per planner kind the methods need (cached by
//      dataset hash and config, so a second run reuses them)
//   4. cells: each one an `afbench train ... --run-dir` child (the unit of work a sweep submits),
//      J at a time, with an overall progress display read from the run folders' progress.csv;
//      a crash or a kill loses only what a cell did since its last checkpoint
//   5. report: summary.md, timing.md, curves and maze paths in <out>/<task>/report
//
// Steps 2-4 are suite/runner.h, the code path `afbench sweep` runs its cells through too.
// Children run in their own process group and die with this process (PR_SET_PDEATHSIG), so
// Ctrl-C reaches only `run`, which stops them with SIGTERM and says how to continue.
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "algos/online/methods.h"
#include "core/error.h"
#include "core/provenance.h"
#include "datasets/tasks.h"
#include "reports/aggregate.h"
#include "reports/budget_note.h"
#include "reports/report.h"
#include "suite/cli/commands.h"
#include "suite/presets.h"
#include "suite/runner.h"

namespace afb::cli {
namespace {

namespace fs = std::filesystem;
using runner::Cell;
using runner::FolderCheck;

struct RunArgs {
  std::string task, methods, seeds, preset = "quick", out = "runs", progress = "auto";
  int64_t steps = 0;
  int jobs = 0;
  bool resume = false, force = false;
  bool seeds_given = false;
  runner::TtFlags tt;
};

// Checks a run folder against the planned cell; sets its state (--force / --resume decide
// what happens to folders that hold something).
void Inspect(Cell& c, const RunArgs& a, std::vector<std::string>* unfinished) {
  const FolderCheck check = runner::InspectRunFolder(c.spec);
  c.state = Cell::State::kNew;
  switch (check.state) {
    case FolderCheck::State::kNew:
      return;
    case FolderCheck::State::kDifferent:
      if (!a.force)
        Fail("{} holds a run with {}; pass --force to replace it or --out DIR to keep both",
             c.spec.dir, check.differs);
      c.replace = true;
      return;
    case FolderCheck::State::kFinished:
      c.state = Cell::State::kFinished;
      if (a.force) {
        c.replace = true;
        c.state = Cell::State::kNew;
      }
      return;
    case FolderCheck::State::kPartial:
      c.state = Cell::State::kPartial;
      if (a.force) {
        c.replace = true;
        c.state = Cell::State::kNew;
      } else if (!a.resume) {
        unfinished->push_back(
            fmt::format("{} (checkpoint at step {})", c.spec.dir, check.checkpoint));
      }
      return;
  }
}

void RunCommand(const RunArgs& a, const std::vector<std::string>& raw_argv) {
  // --- 1. what to run ---
  const TaskSpec& task = FindTask(a.task);
  const Preset& preset = FindPreset(a.preset);
  std::vector<std::string> skipped;
  const std::vector<const online::MethodSpec*> methods =
      runner::ParseMethods(a.methods, preset, &skipped);
  std::vector<int> seeds;
  if (a.seeds_given && a.seeds.empty()) runner::ParseSeeds("");  // the error
  if (!a.seeds_given)
    for (int s = 0; s < preset.seeds; ++s) seeds.push_back(s);
  else
    seeds = runner::ParseSeeds(a.seeds);
  if (a.steps < 0) Fail("--steps must be positive (got {})", a.steps);
  if (a.jobs < 0) Fail("--jobs must be 1 or more (got {})", a.jobs);
  if (a.resume && a.force) Fail("--resume and --force contradict each other; pass one");
  const ProgressBar::Mode mode = runner::ParseProgressMode(a.progress);
  a.tt.CheckUsed(methods);
  const bool runs_tt = std::any_of(methods.begin(), methods.end(), [](const online::MethodSpec* m) {
    return m->planner == online::PlannerKind::kTrajectory;
  });
  const TtSearch tt_search =
      runs_tt ? a.tt.ResolveFor(preset.tt_search, task) : a.tt.Resolve(preset.tt_search);
  const int64_t steps = a.steps > 0 ? a.steps : PresetSteps(preset, task);
  const int64_t eval_every = std::min(preset.eval_every, steps);
  const int cores = std::max(1, static_cast<int>(::sysconf(_SC_NPROCESSORS_ONLN)));
  const std::string self = runner::SelfPath();
  const std::string commit = SourceCommit();
  const std::string task_dir = a.out + "/" + task.name;

  std::vector<Cell> cells;
  for (int seed : seeds)  // seed-major: a partial run compares every method on seed 0 first
    for (const online::MethodSpec* m : methods) {
      Cell c;
      c.spec = runner::MakeCell(task, *m, seed, preset, steps, task_dir);
      c.spec.tt_search = tt_search;
      c.label = m->report_name;
      cells.push_back(std::move(c));
    }
  std::vector<std::string> unfinished;
  for (Cell& c : cells) Inspect(c, a, &unfinished);
  if (!unfinished.empty())
    Fail(
        "{} of the run folders hold unfinished runs (first: {}); pass --resume to continue them "
        "or --force to start them over",
        unfinished.size(), unfinished[0]);
  int to_run = 0;
  for (const Cell& c : cells) to_run += c.state != Cell::State::kFinished;
  const int jobs = std::max(1, a.jobs > 0 ? a.jobs : std::min(cores, std::max(1, to_run)));
  const int threads = std::max(1, cores / jobs);

  std::string method_names;
  for (const auto* m : methods) method_names += (method_names.empty() ? "" : ", ") + m->report_name;
  fmt::print("afbench run: {} with {} ({} runs: {} seeds {}), {} env steps each{}\n", task.name,
             method_names, cells.size(), seeds.size(),
             seeds.size() == 1 ? std::to_string(seeds[0])
                               : fmt::format("{}..{}", seeds.front(), seeds.back()),
             steps, a.steps > 0 ? " (--steps)" : "");
  for (const std::string& s : skipped) fmt::print("  left out: {}\n", s);
  fmt::print(
      "  preset {}{}: {}; eval every {} env steps ({} episodes), planner pretraining {} "
      "updates; {} runs at a time x {} thread(s) on {} cores\n",
      preset.name,
      a.preset == "quick" ? " (the default; --preset paper runs the paper's "
                            "protocol)"
                          : "",
      preset.purpose, eval_every, preset.eval_episodes, preset.planner_updates, jobs, threads,
      cores);
  if (runs_tt)
    fmt::print("  AF-Guide[TT] search: {}{}\n", tt_search.Describe(),
               a.tt.Any() ? " (--tt-* over the preset's)" : "");
  fmt::print("  run folders: {}/<method>/seed-<k>; commit {}\n", task_dir, commit);
  const int finished_before = static_cast<int>(cells.size()) - to_run;
  if (finished_before > 0)
    fmt::print("  {} run(s) already finished (kept; --force reruns them)\n", finished_before);

  const std::vector<std::string> kinds = runner::PlannerKinds(methods);

  // --- 2. dataset ---
  if (!kinds.empty() && to_run > 0) runner::EnsureDataset(task, self);

  // --- 3. planners (cached) ---
  if (to_run > 0)
    for (const std::string& kind : kinds)
      runner::PretrainPlanner(task, kind, preset, cores, a.progress, task_dir, self);

  // --- 4. cells ---
  for (Cell& c : cells)
    c.state = c.state == Cell::State::kFinished ? Cell::State::kDone : Cell::State::kWaiting;
  runner::Display display(mode, fmt::format("{} {}", task.name, preset.name));
  int stopped = 0;
  const bool ran = runner::RunCellPool(
      cells, jobs, display,
      [&](Cell& c) {
        return runner::StartTrain(c.spec, threads, commit, self, /*own_group=*/true);
      },
      &stopped);
  if (!ran) {
    std::string again = runner::CommandLine(raw_argv);
    if (!a.resume) again += " --resume";
    fmt::print(
        "stopped: {} running run(s) stopped at their last checkpoint; `{}` continues where they "
        "left off\n",
        stopped, again);
    std::fflush(stdout);
    std::exit(130);
  }

  // --- 5. report over this invocation's run folders ---
  std::vector<std::string> dirs;
  for (const Cell& c : cells)
    if (fs::exists(c.spec.dir + "/progress.csv")) dirs.push_back(c.spec.dir);
  std::vector<const Cell*> failed;
  for (const Cell& c : cells)
    if (c.state == Cell::State::kFailed) failed.push_back(&c);
  if (!dirs.empty()) {
    reports::ReportOptions o;
    o.out_dir = task_dir + "/report";
    o.title = fmt::format("afbench run --task {}", task.name);
    o.command = runner::CommandLine(raw_argv);
    const reports::ReportData data = reports::LoadRunFolders(dirs);
    if (!data.runs.empty()) {
      reports::WriteReport(data, o);
      // The headline numbers on the terminal.
      const bool scored = task.scored();
      const auto sums = reports::Summaries(
          data.rows, scored ? reports::kReportEvalScore : reports::kReportEvalReturn, o.last_k);
      fmt::print(
          "\n{} after {} env steps ({}, mean ± std over seeds of the last {} evaluations):\n",
          task.name, steps, scored ? "normalized score" : "return", o.last_k);
      for (const auto* m : methods)
        for (const auto& s : sums)
          if (s.method == m->report_name)
            fmt::print("  {:<14} {:>7.1f} ± {:<6.1f} (best {:.1f}, AUC {:.1f}; {} seeds)\n",
                       s.method, s.final_value.mean, s.final_value.std, s.best.mean, s.auc.mean,
                       s.seeds.size());
      for (const std::string& note : reports::BudgetNotes(data, o))
        fmt::print("\nbudget: {}\n\n", note);
      fmt::print(
          "report: {}/summary.md, timing.md, curves-{}.svg{}\n", o.out_dir, task.name,
          task.family == "locomotion" ? "" : fmt::format(", trajectories-{}.svg", task.name));
    }
  }
  if (!failed.empty())
    Fail("{} of {} runs failed; first: {} seed {}: {} (log: {}/train.log)", failed.size(),
         cells.size(), failed[0]->spec.method->report_name, failed[0]->spec.seed, failed[0]->error,
         failed[0]->spec.dir);
}

}  // namespace

void AddRunCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "run", "Run one task end to end: dataset, planner pretraining, every (method, seed), report");
  auto a = std::make_shared<RunArgs>();
  cmd->add_option("--task", a->task, "Task name (see `afbench list`)")->required();
  cmd->add_option("--methods", a->methods,
                  "all (every method this build has) or a list: sac,af-guide,af-guide-sac,"
                  "af-guide-imi,af-guide-tt (default: the preset's set, see `afbench list`)")
      ->check(NonEmpty());
  cmd->add_option("--seeds", a->seeds, "Seeds: a range 0-3 or a list 0,2 (default: the preset's)")
      ->check(NonEmpty());
  cmd->add_option("--preset", a->preset, "Budget: smoke | quick | paper (see `afbench list`)")
      ->capture_default_str();
  cmd->add_option("--steps", a->steps, "Env steps per run (default: the preset's for the task)")
      ->check(IntRange(1, 10000000000));
  cmd->add_option("--out", a->out, "Folder for run folders and the report")->capture_default_str();
  cmd->add_option("--jobs", a->jobs, "Runs at a time (default: one per core)")
      ->check(IntRange(1, 1024));
  cmd->add_flag("--resume", a->resume, "Continue unfinished run folders from their checkpoints");
  cmd->add_flag("--force", a->force, "Start existing run folders over (finished ones too)");
  cmd->add_option("--progress", a->progress, "auto | always | never")->capture_default_str();
  AddTtFlags(cmd, &a->tt, "the preset's, see `afbench list`");
  cmd->callback([a, cmd] {
    a->seeds_given = cmd->count("--seeds") > 0;
    // The command as typed (defaults left out), for the report and the resume hint.
    std::vector<std::string> argv = {"afbench", "run", "--task", a->task};
    runner::AppendSelectionFlags(&argv, a->methods, a->seeds, a->seeds_given, a->preset, a->steps,
                                 a->tt);
    if (a->out != "runs") argv.insert(argv.end(), {"--out", a->out});
    if (a->jobs > 0) argv.insert(argv.end(), {"--jobs", std::to_string(a->jobs)});
    if (a->progress != "auto") argv.insert(argv.end(), {"--progress", a->progress});
    if (a->resume) argv.push_back("--resume");
    RunCommand(*a, argv);
  });
}

}  // namespace afb::cli
