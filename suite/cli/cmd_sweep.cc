// afbench sweep: tasks x methods x seeds, one (task, method, seed) cell per unit of work, on
// this machine's cores (--backend local) or as Slurm job arrays (--backend slurm).
//
// The command line: `sweep --tasks ...` builds the manifest (checked against the one the folder
// holds, if any) and submits the cells not complete; `sweep status DIR`, `sweep resubmit DIR`;
// and the hidden units of work the backends run, `sweep cell` and `sweep pretrain`. The rest is
// afb_sweep, suite/sweep/ (its README.md has the layout of a sweep folder).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "algos/online/methods.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/provenance.h"
#include "datasets/tasks.h"
#include "suite/cli/commands.h"
#include "suite/presets.h"
#include "suite/runner.h"
#include "suite/sweep/cell.h"
#include "suite/sweep/manifest.h"
#include "suite/sweep/slurm.h"
#include "suite/sweep/state.h"
#include "suite/sweep/submit.h"
#include "suite/sweep/util.h"

namespace afb::cli {
namespace {

namespace fs = std::filesystem;

// "a,b" -> {"a", "b"}; empty names are kept (RunSweep refuses them).
std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t comma = s.find(',', start);
    out.push_back(s.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

// The flags of `afbench sweep --tasks ...`.
struct SweepArgs {
  std::string tasks, methods, seeds, preset = "quick", backend = "local", out, name, cells;
  std::string progress = "auto";
  int64_t steps = 0;
  int jobs = 0, threads = 0;
  bool dry_run = false, wait = false, seeds_given = false;
  sweep::SlurmOptions slurm;
  runner::TtFlags tt;
  std::vector<std::string> set;  // --set key=value, repeatable
};

void CheckBackend(const std::string& backend, bool dry_run) {
  if (backend != "local" && backend != "slurm")
    Fail("--backend must be local or slurm (got '{}')", backend);
  if (backend == "slurm" && !dry_run && runner::FindOnPath("sbatch").empty())
    Fail(
        "--backend slurm needs sbatch on PATH (Slurm's client, Debian package slurm-client); "
        "PATH is {}",
        sweep::Env("PATH"));
}

// The manifest the flags ask for, checked against the one the folder holds (if any), then Submit.
void RunSweep(const SweepArgs& a, const std::string& command) {
  // --- what to run ---
  if (a.tasks.empty()) Fail("sweep needs --tasks (a list like maze2d-medium,maze2d-large)");
  std::vector<const TaskSpec*> tasks;
  for (const std::string& name : SplitList(a.tasks)) {
    if (name.empty()) Fail("bad --tasks '{}': an empty name", a.tasks);
    const TaskSpec& t = FindTask(name);  // unknown: one line listing the known ones
    if (std::find(tasks.begin(), tasks.end(), &t) != tasks.end())
      Fail("task {} is listed twice in --tasks", t.name);
    tasks.push_back(&t);
  }
  const Preset& preset = FindPreset(a.preset);
  std::vector<std::string> skipped;
  const std::vector<const online::MethodSpec*> methods =
      runner::ParseMethods(a.methods, preset, &skipped);
  std::vector<int> seeds;
  if (a.seeds_given) {
    seeds = runner::ParseSeeds(a.seeds);
  } else {
    for (int s = 0; s < preset.seeds; ++s) seeds.push_back(s);
  }
  if (a.steps < 0) Fail("--steps must be positive (got {})", a.steps);
  if (a.jobs < 0) Fail("--jobs must be 1 or more (got {})", a.jobs);
  if (a.threads < 0) Fail("--threads must be 1 or more (got {})", a.threads);
  if (a.slurm.cpus_per_task < 1)
    Fail("--cpus-per-task must be 1 or more (got {})", a.slurm.cpus_per_task);
  runner::ParseProgressMode(a.progress);
  a.tt.CheckUsed(methods);
  const TtSearch tt_search = a.tt.Resolve(preset.tt_search);
  for (const online::MethodSpec* m : methods)
    if (m->planner == online::PlannerKind::kTrajectory)
      for (const TaskSpec* t : tasks) a.tt.ResolveFor(preset.tt_search, *t);
  CheckBackend(a.backend, a.dry_run);
  // the resources are only ever written into #SBATCH lines (sweep.json keeps them for a later
  // `resubmit --backend slurm`)
  sweep::CheckSbatchText("--partition", a.slurm.partition);
  sweep::CheckSbatchText("--time", a.slurm.time);
  sweep::CheckSbatchText("--mem", a.slurm.mem);
  if (a.backend == "slurm") sweep::CheckSbatchText("--name", a.name);
  std::vector<int> only;
  if (!a.cells.empty()) only = runner::ParseNumberList(a.cells, "--cells", "cell");

  // --- the manifest ---
  sweep::Manifest m;
  char stamp[32];
  const std::time_t t = std::time(nullptr);
  std::strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", std::localtime(&t));
  m.name = a.name.empty() ? stamp : a.name;
  const std::string dir =
      fs::absolute(a.out.empty() ? "runs/sweep-" + m.name : a.out).lexically_normal().string();
  if (a.name.empty() && !a.out.empty()) m.name = fs::path(dir).filename().string();
  // the folder is in --output and the scripts' command lines; refused before anything is written
  if (a.backend == "slurm")
    sweep::CheckSbatchText(
        a.out.empty() ? "the sweep folder (runs/sweep-<name> in the current folder)" : "--out",
        dir);
  m.commit = SourceCommit();
  m.created = sweep::Now();
  m.command = command;
  m.preset = preset.name;
  m.steps = a.steps;
  m.tt_search = tt_search;
  for (const std::string& kv : a.set) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      Fail("--set {}: expected key=value, e.g. train-every=1 (--set)", kv);
    const std::string key = kv.substr(0, eq), value = kv.substr(eq + 1);
    runner::CheckTrainSetting(key, value);
    for (const auto& [k, v] : m.set)
      if (k == key) Fail("--set {} given twice ({} and {}) (--set)", key, v, value);
    m.set.emplace_back(key, value);
  }
  for (const TaskSpec* task : tasks) m.tasks.push_back(task->name);
  for (const auto* method : methods) m.methods.push_back(method->cli_name);
  m.seeds = seeds;
  m.backend = a.backend;
  m.slurm = a.slurm;
  const std::vector<std::string> kinds = runner::PlannerKinds(methods);
  for (const TaskSpec* task : tasks) {
    std::map<std::string, int> job_of;
    for (const std::string& kind : kinds) {
      job_of[kind] = static_cast<int>(m.pretrain.size());
      m.pretrain.push_back({task->name, kind});
    }
    for (int seed : seeds)  // seed-major within a task, as `afbench run`
      for (const auto* method : methods) {
        sweep::SweepCell c;
        c.task = task->name;
        c.method = method->cli_name;
        c.seed = seed;
        c.total_steps = a.steps > 0 ? a.steps : PresetSteps(preset, *task);
        c.dir = fmt::format("{}/{}/seed-{}", task->name, method->cli_name, seed);
        c.pretrain = method->planner == online::PlannerKind::kNone
                         ? -1
                         : job_of[online::PlannerName(method->planner)];
        m.cells.push_back(c);
      }
  }
  for (const std::string& s : skipped) fmt::print("  left out: {}\n", s);
  // every cell's run settings, before anything is written: a --set one of the methods cannot
  // take (beta for SAC, rtg-target without an AFDT planner), or a budget the batch does not fit
  // in, is refused here, not when that cell starts
  for (int i = 0; i < static_cast<int>(m.cells.size()); ++i) {
    try {
      runner::CellConfig(sweep::Spec(m, dir, i), "").Validate();
    } catch (const Error& e) {
      Fail("cell {} ({}) cannot run: {}", i, sweep::CellName(m.cells[static_cast<size_t>(i)]),
           e.what());
    }
  }

  if (fs::exists(sweep::ManifestPath(dir))) {
    const sweep::Manifest have = sweep::LoadManifest(dir);  // another version: refused
    if (a.backend == "slurm")
      sweep::CheckSbatchText("name in " + sweep::ManifestPath(dir), have.name);
    const std::string differs = sweep::CellsDiffer(have, m);
    if (!differs.empty())
      Fail(
          "{} holds a sweep of other cells ({}); `afbench sweep resubmit {}` continues that "
          "one, or pass another --out",
          dir, differs, dir);
    // the same cells: keep its history, take this command's backend and resources
    sweep::Manifest keep = have;
    keep.backend = m.backend;
    keep.slurm = m.slurm;
    m = keep;
  }
  if (!a.dry_run || !fs::exists(sweep::ManifestPath(dir)))
    WriteFileAtomic(sweep::ManifestPath(dir), m.ToJson());

  sweep::SubmitOptions o;
  o.backend = a.backend;
  o.slurm = a.slurm;
  o.jobs = a.jobs;
  o.threads = a.threads;
  o.dry_run = a.dry_run;
  o.wait = a.wait;
  o.only = only;
  o.progress = a.progress;
  sweep::Submit(m, dir, o);
}

}  // namespace

void AddSweepCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "sweep",
      "Tasks x methods x seeds as (task, method, seed) cells, on this machine or on Slurm");
  cmd->require_subcommand(0, 1);
  auto a = std::make_shared<SweepArgs>();
  cmd->add_option("--tasks", a->tasks, "Tasks, a list: maze2d-medium,maze2d-large");
  cmd->add_option("--methods", a->methods,
                  "all or a list: sac,af-guide,af-guide-sac,af-guide-imi,af-guide-tt (default: "
                  "the preset's set)");
  cmd->add_option("--seeds", a->seeds, "Seeds: a range 0-3 or a list 0,2 (default: the preset's)");
  cmd->add_option("--preset", a->preset, "Budget: smoke | quick | paper")->capture_default_str();
  cmd->add_option("--steps", a->steps, "Env steps per cell (default: the preset's for the task)");
  cmd->add_option("--set", a->set,
                  "A train setting for every cell over the preset's, key=value (repeat it): " +
                      fmt::format("{}", fmt::join(runner::SettableTrainKeys(), ", ")))
      ->take_all()
      ->allow_extra_args(false);
  cmd->add_option("--backend", a->backend, "local | slurm")->capture_default_str();
  cmd->add_option("--out", a->out, "Sweep folder (default runs/sweep-<name or timestamp>)");
  cmd->add_option("--name", a->name, "Sweep name (job names, the default folder)");
  cmd->add_option("--cells", a->cells, "Only these cell indices (of sweep.json), e.g. 3,5");
  cmd->add_option("--jobs", a->jobs, "local: cells at a time (default: one per core)");
  cmd->add_option("--threads", a->threads,
                  "local: threads per cell and per pretraining job (default: cores / jobs)");
  cmd->add_option("--partition", a->slurm.partition, "slurm: partition");
  cmd->add_option("--time", a->slurm.time, "slurm: time limit per job, e.g. 02:00:00");
  cmd->add_option("--mem", a->slurm.mem, "slurm: memory per job, e.g. 4G");
  cmd->add_option("--cpus-per-task", a->slurm.cpus_per_task, "slurm: cores per job (threads)")
      ->capture_default_str();
  cmd->add_flag("--dry-run", a->dry_run, "Write and print the scripts (or plan), run nothing");
  cmd->add_flag("--wait", a->wait, "slurm: wait until the report job is done, then show status");
  cmd->add_option("--progress", a->progress, "local: auto | always | never")->capture_default_str();
  AddTtFlags(cmd, &a->tt, "the preset's, see `afbench list`; recorded in sweep.json");

  CLI::App* status = cmd->add_subcommand("status", "Cells done, running, interrupted, failed");
  auto status_dir = std::make_shared<std::string>();
  status->add_option("DIR", *status_dir, "Sweep folder")->required();
  status->callback([status_dir] {
    const sweep::Manifest m = sweep::LoadManifest(*status_dir);
    std::map<std::string, int> counts;
    sweep::PrintStatusTable(m, fs::absolute(*status_dir).lexically_normal().string(), &counts);
  });

  CLI::App* resubmit = cmd->add_subcommand(
      "resubmit", "Run the cells of a sweep folder that are not complete (its manifest's backend)");
  auto r = std::make_shared<sweep::SubmitOptions>();
  auto r_dir = std::make_shared<std::string>();
  auto r_cells = std::make_shared<std::string>();
  resubmit->add_option("DIR", *r_dir, "Sweep folder")->required();
  resubmit->add_option("--cells", *r_cells, "Only these cell indices, e.g. 3,5");
  resubmit->add_option("--backend", r->backend, "local | slurm (default: the manifest's)");
  resubmit->add_option("--jobs", r->jobs, "local: cells at a time");
  resubmit->add_option("--threads", r->threads, "local: threads per cell and pretraining job");
  resubmit->add_flag("--dry-run", r->dry_run, "Write and print the scripts (or plan) only");
  resubmit->add_flag("--wait", r->wait, "slurm: wait until the report job is done");
  resubmit->add_option("--progress", r->progress, "local: auto | always | never");
  resubmit->callback([r, r_dir, r_cells] {
    const std::string dir = fs::absolute(*r_dir).lexically_normal().string();
    const sweep::Manifest m = sweep::LoadManifest(dir);
    sweep::SubmitOptions o = *r;
    if (o.backend.empty()) o.backend = m.backend;
    CheckBackend(o.backend, o.dry_run);
    if (o.backend == "slurm") {
      sweep::CheckSbatchText("the sweep folder path", dir);
      sweep::CheckManifestSbatchText(m, dir);
    }
    runner::ParseProgressMode(o.progress);
    if (o.jobs < 0) Fail("--jobs must be 1 or more (got {})", o.jobs);
    if (o.threads < 0) Fail("--threads must be 1 or more (got {})", o.threads);
    o.slurm = m.slurm;
    if (!r_cells->empty()) o.only = runner::ParseNumberList(*r_cells, "--cells", "cell");
    sweep::Submit(m, dir, o);
  });

  // The hidden units of work the backends run.
  auto u_dir = std::make_shared<std::string>();
  auto u_index = std::make_shared<int>(-1);
  auto u_threads = std::make_shared<int>(0);
  CLI::App* cell = cmd->add_subcommand("cell", "Run one cell of a sweep folder")->group("");
  cell->add_option("DIR", *u_dir)->required();
  cell->add_option("--index", *u_index)->required();
  cell->add_option("--threads", *u_threads);
  cell->callback([u_dir, u_index, u_threads] {
    sweep::RunCell(fs::absolute(*u_dir).lexically_normal().string(), *u_index, *u_threads);
  });
  CLI::App* pre = cmd->add_subcommand("pretrain", "Run one pretraining job of a sweep")->group("");
  pre->add_option("DIR", *u_dir)->required();
  pre->add_option("--index", *u_index)->required();
  pre->add_option("--threads", *u_threads);
  pre->callback([u_dir, u_index, u_threads] {
    sweep::RunPretrainJob(fs::absolute(*u_dir).lexically_normal().string(), *u_index, *u_threads);
  });

  cmd->callback([a, cmd] {
    if (!cmd->get_subcommands().empty()) return;  // status, resubmit, cell, pretrain ran
    a->seeds_given = cmd->count("--seeds") > 0;
    // The command as typed (defaults left out), for the manifest and the report.
    std::vector<std::string> argv = {"afbench", "sweep", "--tasks", a->tasks};
    runner::AppendSelectionFlags(&argv, a->methods, a->seeds, a->seeds_given, a->preset, a->steps,
                                 a->tt);
    for (const std::string& kv : a->set) argv.insert(argv.end(), {"--set", kv});
    argv.insert(argv.end(), {"--backend", a->backend});
    if (!a->out.empty()) argv.insert(argv.end(), {"--out", a->out});
    if (!a->name.empty()) argv.insert(argv.end(), {"--name", a->name});
    RunSweep(*a, runner::CommandLine(argv));
  });
}

}  // namespace afb::cli
