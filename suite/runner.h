// One (task, method, seed) cell, run the same way by `afbench run` and `afbench sweep`.
//
//   arguments   ParseSeeds / ParseMethods / ParseProgressMode: the flags both commands share
//   children    Spawn / RunForwarding: afbench children that die with their parent
//   a cell      CellSpec (what to run, where) -> InspectRunFolder (new / partial / finished /
//               a different run) -> StartTrain (an `afbench train --run-dir` child logging to
//               the folder's train.log; it resumes from the folder's checkpoint)
//   its inputs  EnsureDataset (`afbench dataset make` when missing) and PretrainPlanner
//               (`afbench pretrain`, cached; records <task dir>/pretrain-<kind>.json)
//   many cells  CellPool: J children at a time with a progress display read from the run
//               folders' progress.csv; SIGINT / SIGTERM stop them at their last checkpoint
#pragma once

#include <sys/types.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "algos/online/methods.h"
#include "algos/online/run_config.h"
#include "core/progress.h"
#include "core/timer.h"
#include "datasets/tasks.h"
#include "suite/presets.h"

namespace afb::runner {

// ---------------------------------------------------------------------------------------------
// Arguments

// "0-3" | "0,2" | "1" | "0-2,5" -> sorted distinct numbers; `flag` and `noun` name them in the
// error ("bad --seeds '3-1': range 3-1 runs backwards; ...").
std::vector<int> ParseNumberList(const std::string& spec, const std::string& flag,
                                 const std::string& noun);
inline std::vector<int> ParseSeeds(const std::string& spec) {
  return ParseNumberList(spec, "--seeds", "seed");
}
// Why this build cannot run a method ("" when it can).
std::string Unavailable(const online::MethodSpec& m);
// --methods: "" = the preset's default set, "all" = every method this build has, or a list
// (sorted into the paper's order). Methods left out are described in `skipped`.
std::vector<const online::MethodSpec*> ParseMethods(const std::string& spec, const Preset& preset,
                                                    std::vector<std::string>* skipped);
ProgressBar::Mode ParseProgressMode(const std::string& s);
// Planner kinds ("afdt", "imi", "tt") the methods need, sorted.
std::vector<std::string> PlannerKinds(const std::vector<const online::MethodSpec*>& methods);

// The --tt-* flags as given (by kTtSearchFields index); unset ones come from a preset.
struct TtFlags {
  std::array<std::optional<int>, kTtSearchFields.size()> values;
  bool Any() const;
  std::string First() const;  // the first given flag's name ("--tt-beam"), "" if none
  // `base` with the given values over it, validated (TtSearch::Validate).
  TtSearch Resolve(const TtSearch& base) const;
  // Resolve, then checked against the tt planner model `task` pretrains (its window and bins:
  // TtSearch::CheckModel), so a search that cannot run is refused before any work starts.
  TtSearch ResolveFor(const TtSearch& base, const TaskSpec& task) const;
  // --tt-* flags apply to AF-Guide[TT] only: given without af-guide-tt among `methods` they
  // are an error saying how to include it.
  void CheckUsed(const std::vector<const online::MethodSpec*>& methods) const;
};

// ---------------------------------------------------------------------------------------------
// Child processes

// This binary (/proc/self/exe), for the children.
std::string SelfPath();
// "afbench a b c" for argv = {<path>, a, b, c}.
std::string CommandLine(const std::vector<std::string>& argv);
// Appends the cell-selection flags `run` and `sweep` share, as typed (defaults left out):
// --methods, --seeds (when given), --preset (when not quick), --steps (when set), the --tt-*
// flags given.
void AppendSelectionFlags(std::vector<std::string>* argv, const std::string& methods,
                          const std::string& seeds, bool seeds_given, const std::string& preset,
                          int64_t steps, const TtFlags& tt);
// Forks and execs argv[0]. stdout goes to `stdout_fd` (-1: inherited), stderr to `stderr_fd`
// (-1: inherited); `own_group` puts the child in its own process group (terminal Ctrl-C then
// reaches only us). The child starts with no signal blocked and gets SIGTERM when this process
// dies.
pid_t Spawn(const std::vector<std::string>& argv, int stdout_fd, int stderr_fd, bool own_group);
// Exit code of a finished child, or 128 + signal.
int ExitCode(int status);
// Waits for a child to end (retrying on EINTR); its ExitCode.
int WaitChild(pid_t pid);
// The same while a StopSignals object lives: a stop this process receives goes on to the child
// as SIGTERM, once (it then saves its state and exits), checked every 50 ms.
int WaitChildPassingStops(pid_t pid);
// Runs a child to completion with its stdout passed through line by line (indented); its
// one-line error ("afbench: error: ...") is held back in `error_line` instead. With
// `capture_stderr` false the child's stderr stays ours. `output` (optional) gets every line.
// With `stop_signal` given, a SIGTERM or SIGINT that reaches this process while the child runs
// goes on to the child as SIGTERM (so that it can save its state and exit 3) and is recorded
// there (0: none).
int RunForwarding(const std::vector<std::string>& argv, bool capture_stderr,
                  std::string* error_line, std::string* output, int* stop_signal = nullptr);
// Runs a program found on PATH to completion; returns its exit code (127: could not start).
int RunCaptured(const std::vector<std::string>& argv, std::string* out, std::string* err);
// The full path of `program` on PATH, "" if it is not there.
std::string FindOnPath(const std::string& program);

// ---------------------------------------------------------------------------------------------
// A cell

struct CellSpec {
  const TaskSpec* task = nullptr;
  const online::MethodSpec* method = nullptr;
  int seed = 0;
  const Preset* preset = nullptr;
  int64_t total_steps = 0;  // env steps
  std::string dir;          // run folder: <task dir>/<method>/seed-<k>
  std::string task_dir;     // holds pretrain-<kind>.json records
  TtSearch tt_search;       // af-guide-tt cells: the beam search (MakeCell: the preset's)
  // train-level settings over the preset's (sweep --set key=value): `--key value` for the child
  std::vector<std::pair<std::string, std::string>> train_settings;

  int64_t EvalEvery() const;
};
// The cell of (task, method, seed) below `task_dir`; steps 0 = the preset's for the task; the
// preset's AF-Guide[TT] search.
CellSpec MakeCell(const TaskSpec& task, const online::MethodSpec& method, int seed,
                  const Preset& preset, int64_t steps, const std::string& task_dir);

// What a run folder holds, compared with the cell planned for it.
struct FolderCheck {
  enum class State { kNew, kPartial, kFinished, kDifferent } state = State::kNew;
  int64_t checkpoint = 0;  // last checkpoint step (kPartial, kFinished)
  std::string differs;     // kDifferent: "total_steps 1000 (this run: 1500)"
};
// The folder's config.json against the cell's (CellConfig): the same run is kPartial or
// kFinished (reports::RunFolderFinished at the cell's steps), anything else kDifferent with the
// first setting that differs (or why the file cannot be read as a run's config: another version's,
// an AF-Guide[TT] run from before its search was recorded).
FolderCheck InspectRunFolder(const CellSpec& c);

// The last line of a log (its error message without the "afbench: error: " prefix).
std::string LastLogLine(const std::string& path);

// The train settings a sweep may set for its cells (`--set key=value`; the key is the train
// flag without its dashes). The preset owns steps, evaluation, checkpoints and planner budget,
// the sweep owns threads and folders, so those are not among them. Checks the value the way
// `afbench train` checks the flag; afb::Error names the key and the valid range.
std::vector<std::string> SettableTrainKeys();
void CheckTrainSetting(const std::string& key, const std::string& value);

// The run a cell is, as its config.json records it: the task, method and seed, the preset's
// budget, evaluation, checkpoints and planner, the cell's AF-Guide[TT] search and its train
// settings; `commit` is recorded. It is the contract between a cell and its train child.
online::OnlineConfig CellConfig(const CellSpec& c, const std::string& commit);
// The `afbench train` command line of a cell: `train --run-dir DIR` (the run is its config.json)
// with the threads, progress and commit.
std::vector<std::string> TrainArgv(const CellSpec& c, int threads, const std::string& commit,
                                   const std::string& self);
// Creates the run folder, writes its config.json (CellConfig) unless it has one, copies
// <task dir>/pretrain-<kind>.json into it as pretrain.json, appends the command to its train.log
// and starts the train child writing there.
pid_t StartTrain(const CellSpec& c, int threads, const std::string& commit, const std::string& self,
                 bool own_group);

// ---------------------------------------------------------------------------------------------
// A cell's inputs

// Finds the task's dataset or makes it with an `afbench dataset make` child; prints one line.
void EnsureDataset(const TaskSpec& task, const std::string& self);

// Pretraining record of one planner kind: <task dir>/pretrain-<kind>.json, copied into each
// guided cell as pretrain.json (timing.md reads it).
struct PretrainRecord {
  std::string planner;
  int64_t updates = 0;
  double wall_s = -1;  // -1: found in the cache, not trained by a run into this folder
  // The update wall_s starts from: 0 for a whole pretraining, N when it resumed a stopped one
  // at update N (wall_s then times updates N to `updates` only).
  int64_t timed_from = 0;
  std::string command;
  std::string ToJson() const;
};
// Pretrains (or finds in the cache) the task's `kind` planner with an `afbench pretrain`
// child and writes its record into `task_dir`. Throws afb::Error when pretraining fails and
// afb::Interrupted when it was stopped (SIGTERM or SIGINT, passed on to the child, which keeps
// its training state; the same command resumes it).
PretrainRecord PretrainPlanner(const TaskSpec& task, const std::string& kind, const Preset& preset,
                               int threads, const std::string& progress,
                               const std::string& task_dir, const std::string& self);
// The planner file that pretraining makes (or finds) in the cache: reads the task's dataset for
// the cache key, so throws where the dataset is missing or unreadable.
std::string PretrainPlannerFile(const TaskSpec& task, const std::string& kind,
                                const Preset& preset);
// How far that pretraining has come, read from the training state it keeps beside the planner
// file while it trains: "state saved at update N of M", or "" when there is no readable state.
// The first form is given the planner file; the second finds it (PretrainPlannerFile) and says
// "" too when there is no dataset yet.
std::string PretrainProgressNote(const std::string& planner_file, const Preset& preset);
std::string PretrainProgressNote(const TaskSpec& task, const std::string& kind,
                                 const Preset& preset);

// ---------------------------------------------------------------------------------------------
// Many cells: a pool of children with a progress display

struct Cell {
  CellSpec spec;
  std::string label;  // "SAC" (run) or "maze2d-large SAC" (sweep): events and display lines
  std::string log;    // whose last line explains a failure ("": the run folder's train.log)
  enum class State { kNew, kPartial, kFinished, kWaiting, kRunning, kDone, kFailed } state;
  bool replace = false;  // remove the folder before starting
  // while running (read from progress.csv)
  pid_t pid = -1;
  Stopwatch clock;
  int64_t steps = 0, start_steps = 0;
  double sps = 0, score = NAN;
  double rows_mtime = 0;  // progress.csv modification time (s since epoch)
  std::string error;
};

// Latest step, env steps/s and eval score of a run folder into the cell.
void ReadCellProgress(Cell& c);

// One overall line and one line per running cell, redrawn in place on a terminal; on a pipe or
// file, events plus an overall line every minute.
class Display {
 public:
  Display(ProgressBar::Mode mode, std::string label);
  // A line that stays (a cell started, finished or failed).
  void Event(const std::string& line);
  void Draw(const std::vector<Cell>& cells, bool force = false);
  void Clear();

 private:
  std::string label_;
  bool tty_ = false, quiet_ = false;
  int drawn_ = 0;
  Stopwatch clock_;
  double last_draw_ = -1e9;
};

// Runs the kWaiting cells `jobs` at a time: `launch` starts one (and returns its pid), the
// pool reaps it (kDone on exit 0, kFailed with the last line of its train.log otherwise) and
// prints events. SIGINT / SIGTERM stop it: running cells get SIGTERM to their process group
// and go back to kWaiting (`stopped` counts them); then it returns false.
bool RunCellPool(std::vector<Cell>& cells, int jobs, Display& display,
                 const std::function<pid_t(Cell&)>& launch, int* stopped);

}  // namespace afb::runner
