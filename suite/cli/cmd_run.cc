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
// Children run in their own process group and die with this process (PR_SET_PDEATHSIG), so
// Ctrl-C reaches only `run`, which stops them with SIGTERM and says how to continue.
#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "algos/online/methods.h"
#include "datasets/cache.h"
#include "reports/aggregate.h"
#include "reports/metric_sink.h"
#include "reports/provenance.h"
#include "reports/report.h"
#include "suite/cli/commands.h"
#include "suite/core/atomic_file.h"
#include "suite/core/error.h"
#include "suite/core/progress.h"
#include "suite/core/timer.h"
#include "suite/presets.h"
#include "suite/tasks.h"

namespace afb::cli {
namespace {

namespace fs = std::filesystem;

struct RunArgs {
  std::string task, methods, seeds, preset = "quick", out = "runs", progress = "auto";
  int64_t steps = 0;
  int jobs = 0;
  bool resume = false, force = false;
  bool seeds_given = false;
};

// ---------------------------------------------------------------------------------------------
// Arguments

// "0-3" | "0,2" | "1" | "0-2,5" -> sorted distinct seeds.
std::vector<int> ParseSeeds(const std::string& spec) {
  auto bad = [&](const std::string& why) -> std::vector<int> {
    Fail("bad --seeds '{}': {}; use a range like 0-3 or a list like 0,2", spec, why);
  };
  auto number = [&](const std::string& s) {
    if (s.empty() || s.size() > 6 || s.find_first_not_of("0123456789") != std::string::npos)
      bad(fmt::format("'{}' is not a seed (0 or more)", s));
    return std::stoi(s);
  };
  if (spec.empty()) bad("empty");
  std::set<int> seeds;
  size_t start = 0;
  while (start <= spec.size()) {
    const size_t comma = spec.find(',', start);
    const std::string part =
        spec.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const size_t dash = part.find('-');
    if (dash == std::string::npos) {
      if (!seeds.insert(number(part)).second) bad(fmt::format("seed {} twice", part));
    } else {
      const int lo = number(part.substr(0, dash)), hi = number(part.substr(dash + 1));
      if (lo > hi) bad(fmt::format("range {} runs backwards", part));
      for (int s = lo; s <= hi; ++s)
        if (!seeds.insert(s).second) bad(fmt::format("seed {} twice", s));
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return {seeds.begin(), seeds.end()};
}

// Why this build cannot run a method ("" when it can).
std::string Unavailable(const online::MethodSpec& m) {
#if !__has_include("algos/planners/aftt_planner.h")
  if (m.planner == online::PlannerKind::kTrajectory)
    return "its AFTT planner (planner kind tt) is not built yet (issue 8)";
#endif
  return "";
}

// --methods: "" = the preset's default set, "all" = every method this build has, or a list.
std::vector<const online::MethodSpec*> ParseMethods(const std::string& spec, const Preset& preset,
                                                    std::vector<std::string>* skipped) {
  std::vector<const online::MethodSpec*> out;
  if (spec.empty() && !preset.default_methods.empty()) {
    for (const std::string& name : preset.default_methods) {
      const online::MethodSpec& m = online::FindMethod(name);
      if (Unavailable(m).empty()) out.push_back(&m);
    }
    for (const online::MethodSpec& m : online::AllMethods())
      if (std::find(out.begin(), out.end(), &m) == out.end())
        skipped->push_back(
            fmt::format("{} (not in the {} preset's default set; --methods all or a list with "
                        "{} runs it)",
                        m.report_name, preset.name, m.cli_name));
    return out;
  }
  if (spec.empty() || spec == "all") {
    for (const online::MethodSpec& m : online::AllMethods()) {
      const std::string why = Unavailable(m);
      if (why.empty())
        out.push_back(&m);
      else
        skipped->push_back(fmt::format("{} ({})", m.report_name, why));
    }
    return out;
  }
  size_t start = 0;
  while (true) {
    const size_t comma = spec.find(',', start);
    const std::string name =
        spec.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const online::MethodSpec& m = online::FindMethod(name);  // unknown: one line listing them
    const std::string why = Unavailable(m);
    if (!why.empty()) Fail("method {} is not available in this build: {}", m.cli_name, why);
    if (std::find(out.begin(), out.end(), &m) != out.end())
      Fail("method {} is listed twice in --methods", m.cli_name);
    out.push_back(&m);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  // Paper order, whatever order they were typed in.
  std::sort(out.begin(), out.end(), [](const online::MethodSpec* a, const online::MethodSpec* b) {
    return reports::MethodRank(a->report_name) < reports::MethodRank(b->report_name);
  });
  return out;
}

// ---------------------------------------------------------------------------------------------
// Child processes

volatile std::sig_atomic_t g_stop = 0;
void OnStopSignal(int) { g_stop = 1; }

// This binary, for the children.
std::string SelfPath() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) Fail("cannot find the afbench binary (/proc/self/exe): {}", ec.message());
  return p.string();
}

std::string CommandLine(const std::vector<std::string>& argv) {
  std::string s = "afbench";
  for (size_t i = 1; i < argv.size(); ++i) s += " " + argv[i];
  return s;
}

// Forks and execs argv. stdout goes to `stdout_fd` (-1: inherited), stderr to `stderr_fd`
// (-1: inherited); `own_group` puts the child in its own process group (terminal Ctrl-C then
// reaches only us). The child dies with this process.
pid_t Spawn(const std::vector<std::string>& argv, int stdout_fd, int stderr_fd, bool own_group) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) Fail("cannot start {}: {}", CommandLine(argv), std::strerror(errno));
  if (pid == 0) {
    if (own_group) ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(1);  // the parent died before prctl
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
    if (stdout_fd >= 0) ::dup2(stdout_fd, STDOUT_FILENO);
    if (stderr_fd >= 0) ::dup2(stderr_fd, STDERR_FILENO);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  return pid;
}

// Exit code of a finished child, or 128 + signal.
int ExitCode(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

// Runs a child to completion with its stdout passed through line by line; its one-line error
// ("afbench: error: ...") is held back and returned instead. Returns the exit code.
// With `capture_stderr` false the child's stderr stays ours (its progress bar draws there, and
// its error line too).
int RunForwarding(const std::vector<std::string>& argv, bool capture_stderr,
                  std::string* error_line, std::string* output) {
  int fds[2];
  if (::pipe(fds) != 0) Fail("pipe: {}", std::strerror(errno));
  const pid_t pid = Spawn(argv, fds[1], capture_stderr ? fds[1] : -1, /*own_group=*/false);
  ::close(fds[1]);
  std::string pending;
  char buf[4096];
  ssize_t n;
  auto line_done = [&](const std::string& line) {
    if (output) *output += line + "\n";
    static constexpr std::string_view kError = "afbench: error: ";
    if (line.rfind(kError, 0) == 0) {
      *error_line = line.substr(kError.size());
      return;
    }
    fmt::print("  {}\n", line);
    std::fflush(stdout);
  };
  while ((n = ::read(fds[0], buf, sizeof(buf))) != 0) {
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    pending.append(buf, n);
    for (size_t nl; (nl = pending.find('\n')) != std::string::npos;) {
      line_done(pending.substr(0, nl));
      pending.erase(0, nl + 1);
    }
  }
  if (!pending.empty()) line_done(pending);
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return ExitCode(status);
}

// ---------------------------------------------------------------------------------------------
// Cells

struct Cell {
  const online::MethodSpec* method = nullptr;
  int seed = 0;
  std::string dir;
  int64_t total_steps = 0;
  enum class State { kNew, kPartial, kFinished, kWaiting, kRunning, kDone, kFailed } state;
  bool replace = false;  // --force: remove the folder before starting
  // while running (read from progress.csv)
  pid_t pid = -1;
  Stopwatch clock;
  int64_t steps = 0, start_steps = 0;
  double sps = 0, score = NAN;
  double rows_mtime = 0;  // progress.csv modification time (s since epoch)
  std::string error;
};

int64_t LatestCheckpoint(const std::string& dir) {
  const std::string latest = dir + "/checkpoint/LATEST";
  if (!fs::exists(latest)) return 0;
  try {
    return std::stoll(ReadFile(latest));
  } catch (const std::exception&) {
    return 0;
  }
}

// Latest step, env steps/s and eval score of a running cell.
void ReadCellProgress(Cell& c) {
  const std::string path = c.dir + "/progress.csv";
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return;
  std::vector<reports::MetricRow> rows;
  try {
    rows = reports::ReadMetrics(path);
  } catch (const Error&) {
    return;  // being rewritten; next time
  }
  c.rows_mtime = st.st_mtim.tv_sec + 1e-9 * st.st_mtim.tv_nsec;
  for (const reports::MetricRow& r : rows) {
    c.steps = std::max(c.steps, r.env_step);
    if (r.metric == reports::kReportStepsPerSecond) c.sps = r.value;
    if (r.metric == reports::kReportEvalScore) c.score = r.value;
  }
}

// The step count shown between evaluations: the last logged step advanced at the last rate.
int64_t EstimatedSteps(const Cell& c, int64_t eval_every) {
  if (c.state != Cell::State::kRunning || c.sps <= 0 || c.rows_mtime <= 0) return c.steps;
  const double now = std::chrono::duration<double>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
  const int64_t est = c.steps + static_cast<int64_t>(c.sps * std::max(0.0, now - c.rows_mtime));
  return std::min({est, c.steps + eval_every, c.total_steps});
}

// The last line of a cell's train.log (its error message).
std::string LastLogLine(const std::string& path) {
  if (!fs::exists(path)) return "no train.log";
  std::string text = ReadFile(path), last;
  size_t end = text.size();
  while (end > 0) {
    const size_t begin = text.rfind('\n', end - 1);
    const size_t b = begin == std::string::npos ? 0 : begin + 1;
    last = text.substr(b, end - b);
    if (!last.empty()) break;
    if (begin == std::string::npos) break;
    end = begin;
  }
  static constexpr std::string_view kError = "afbench: error: ";
  if (last.rfind(kError, 0) == 0) last = last.substr(kError.size());
  return last.empty() ? "train.log is empty" : last;
}

// ---------------------------------------------------------------------------------------------
// The progress display: one overall line and one line per running cell, redrawn in place on a
// terminal; on a pipe or file, events plus an overall line every minute.

class Display {
 public:
  Display(ProgressBar::Mode mode, std::string label) : label_(std::move(label)) {
    tty_ = mode == ProgressBar::Mode::kAlways ||
           (mode == ProgressBar::Mode::kAuto && ::isatty(STDERR_FILENO));
    quiet_ = mode == ProgressBar::Mode::kNever;
  }

  // A line that stays (a cell started, finished or failed).
  void Event(const std::string& line) {
    Clear();
    fmt::print("{}\n", line);
    std::fflush(stdout);
  }

  void Draw(const std::vector<Cell>& cells, int64_t eval_every, bool force = false) {
    const double now = clock_.Seconds();
    if (!force && now - last_draw_ < (tty_ ? 1.0 : 60.0)) return;
    last_draw_ = now;
    // overall counts, steps, rate
    int done = 0, running = 0, waiting = 0, failed = 0;
    int64_t total = 0, steps = 0, session = 0;
    double rate = 0;
    for (const Cell& c : cells) {
      total += c.total_steps;
      const int64_t s = c.state == Cell::State::kDone ? c.total_steps : EstimatedSteps(c, eval_every);
      steps += s;
      if (c.state == Cell::State::kDone) ++done;
      if (c.state == Cell::State::kFailed) ++failed;
      if (c.state == Cell::State::kWaiting) ++waiting;
      if (c.state == Cell::State::kRunning) {
        ++running;
        rate += c.sps;
      }
      if (c.state == Cell::State::kRunning || c.state == Cell::State::kDone)
        session += std::max<int64_t>(0, s - c.start_steps);
    }
    // ETA at the running cells' current rate (the session's average until they report one).
    const double avg = now > 0 ? session / now : 0;
    const double eta = rate > 0 ? (total - steps) / rate : avg > 0 ? (total - steps) / avg : NAN;
    std::vector<std::string> lines;
    lines.push_back(fmt::format(
        "{}: {}/{} runs done, {} running, {} waiting{} | {}/{} env steps | {}/s | elapsed {} | "
        "ETA {}",
        label_, done, cells.size(), running, waiting, failed ? fmt::format(", {} failed", failed) : "",
        FormatCount(steps), FormatCount(total), FormatCount(rate > 0 ? rate : avg),
        FormatDuration(now), FormatDuration(eta)));
    if (tty_)
      for (const Cell& c : cells) {
        if (c.state != Cell::State::kRunning) continue;
        const int64_t s = EstimatedSteps(c, eval_every);
        const double frac = c.total_steps > 0 ? double(s) / c.total_steps : 0;
        std::string bar(static_cast<int>(frac * 16), '#');
        bar.resize(16, '.');
        lines.push_back(fmt::format(
            "  {:<14} seed {:<3} [{}] {:>6}/{:<6} {:>6}/s  ETA {:>6}  {}", c.method->report_name,
            c.seed, bar, FormatCount(s), FormatCount(c.total_steps),
            c.sps > 0 ? FormatCount(c.sps) : "-",
            c.sps > 0 ? FormatDuration((c.total_steps - s) / c.sps) : "?",
            std::isfinite(c.score) ? fmt::format("score {:.1f}", c.score) : "starting"));
      }
    if (quiet_) return;
    Clear();
    std::string text;
    for (const std::string& l : lines) text += l + "\n";
    std::fputs(text.c_str(), tty_ ? stderr : stdout);
    std::fflush(tty_ ? stderr : stdout);
    drawn_ = tty_ ? static_cast<int>(lines.size()) : 0;
  }

  void Clear() {
    if (drawn_ > 0) std::fprintf(stderr, "\033[%dF\033[J", drawn_);
    drawn_ = 0;
  }

 private:
  std::string label_;
  bool tty_ = false, quiet_ = false;
  int drawn_ = 0;
  Stopwatch clock_;
  double last_draw_ = -1e9;
};

// ---------------------------------------------------------------------------------------------

ProgressBar::Mode ParseProgressMode(const std::string& s) {
  if (s == "auto") return ProgressBar::Mode::kAuto;
  if (s == "always") return ProgressBar::Mode::kAlways;
  if (s == "never") return ProgressBar::Mode::kNever;
  Fail("--progress must be auto, always or never (got '{}')", s);
}

// Checks a run folder against the planned cell; sets its state.
void Inspect(Cell& c, const Preset& preset, int64_t eval_every, int eval_episodes,
             const RunArgs& a, std::vector<std::string>* unfinished) {
  c.state = Cell::State::kNew;
  if (!fs::exists(c.dir + "/config.json")) return;
  const auto j = nlohmann::json::parse(ReadFile(c.dir + "/config.json"), nullptr, false);
  std::string differs;
  if (j.is_discarded()) {
    differs = "an unreadable config.json";
  } else {
    auto check = [&](const char* key, const nlohmann::json& want) {
      if (differs.empty() && j.contains(key) && j[key] != want)
        differs = fmt::format("{} {} (this run: {})", key, j[key].dump(), want.dump());
    };
    check("method", c.method->cli_name);
    check("seed", c.seed);
    check("total_steps", c.total_steps);
    check("eval_every", eval_every);
    check("eval_episodes", eval_episodes);
    check("preset", preset.name);
  }
  if (!differs.empty()) {
    if (!a.force)
      Fail("{} holds a run with {}; pass --force to replace it or --out DIR to keep both", c.dir,
           differs);
    c.replace = true;
    return;
  }
  const int64_t at = LatestCheckpoint(c.dir);
  if (at >= c.total_steps) {
    c.state = Cell::State::kFinished;
    if (a.force) {
      c.replace = true;
      c.state = Cell::State::kNew;
    }
    return;
  }
  c.state = Cell::State::kPartial;
  if (a.force) {
    c.replace = true;
    c.state = Cell::State::kNew;
  } else if (!a.resume) {
    unfinished->push_back(fmt::format("{} (checkpoint at step {})", c.dir, at));
  }
}

// Pretraining record of one planner kind: <out>/<task>/pretrain-<kind>.json, copied into each
// guided cell as pretrain.json (timing.md reads it).
struct PretrainRecord {
  std::string planner;
  int64_t updates = 0;
  double wall_s = -1;  // -1: found in the cache, not trained by a run into this folder
  std::string command;
  std::string ToJson() const {
    nlohmann::ordered_json j;
    j["planner"] = planner;
    j["updates"] = updates;
    j["wall_s"] = wall_s;
    j["command"] = command;
    return j.dump(2) + "\n";
  }
};

void RunCommand(const RunArgs& a, const std::vector<std::string>& raw_argv) {
  // --- 1. what to run ---
  const TaskSpec& task = FindTask(a.task);
  const Preset& preset = FindPreset(a.preset);
  std::vector<std::string> skipped;
  const std::vector<const online::MethodSpec*> methods = ParseMethods(a.methods, preset, &skipped);
  std::vector<int> seeds;
  if (a.seeds_given && a.seeds.empty()) ParseSeeds("");  // the error
  if (!a.seeds_given)
    for (int s = 0; s < preset.seeds; ++s) seeds.push_back(s);
  else
    seeds = ParseSeeds(a.seeds);
  if (a.steps < 0) Fail("--steps must be positive (got {})", a.steps);
  if (a.jobs < 0) Fail("--jobs must be 1 or more (got {})", a.jobs);
  if (a.resume && a.force) Fail("--resume and --force contradict each other; pass one");
  const ProgressBar::Mode mode = ParseProgressMode(a.progress);
  const int64_t steps = a.steps > 0 ? a.steps : PresetSteps(preset, task);
  const int64_t eval_every = std::min(preset.eval_every, steps);
  const int cores = std::max(1, static_cast<int>(::sysconf(_SC_NPROCESSORS_ONLN)));
  const std::string self = SelfPath();
  const std::string commit = reports::SourceCommit();
  const std::string task_dir = a.out + "/" + task.name;

  std::vector<Cell> cells;
  for (int seed : seeds)  // seed-major: a partial run compares every method on seed 0 first
    for (const online::MethodSpec* m : methods) {
      Cell c;
      c.method = m;
      c.seed = seed;
      c.dir = fmt::format("{}/{}/seed-{}", task_dir, m->cli_name, seed);
      c.total_steps = steps;
      cells.push_back(std::move(c));
    }
  std::vector<std::string> unfinished;
  for (Cell& c : cells) Inspect(c, preset, eval_every, preset.eval_episodes, a, &unfinished);
  if (!unfinished.empty())
    Fail("{} of the run folders hold unfinished runs (first: {}); pass --resume to continue them "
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
  fmt::print("  preset {}{}: {}; eval every {} env steps ({} episodes), planner pretraining {} "
             "updates; {} runs at a time x {} thread(s) on {} cores\n",
             preset.name, a.preset == "quick" ? " (the default; --preset paper runs the paper's "
                                                "protocol)"
                                              : "",
             preset.purpose, eval_every, preset.eval_episodes, preset.planner_updates, jobs,
             threads, cores);
  fmt::print("  run folders: {}/<method>/seed-<k>; commit {}\n", task_dir, commit);
  const int finished_before = static_cast<int>(cells.size()) - to_run;
  if (finished_before > 0)
    fmt::print("  {} run(s) already finished (kept; --force reruns them)\n", finished_before);

  std::set<std::string> kinds;  // planner kinds the methods need
  for (const auto* m : methods)
    if (m->planner != online::PlannerKind::kNone) kinds.insert(online::PlannerName(m->planner));

  // --- 2. dataset ---
  if (!kinds.empty() && to_run > 0) {
    try {
      const std::string path = data::FindDatasetFile(task.name, task.d4rl_file);
      fmt::print("dataset: {}\n", path);
    } catch (const Error&) {
      fmt::print("dataset: not found; making it with `afbench dataset make --task {}`\n",
                 task.name);
      std::fflush(stdout);
      std::string error;
      const int code = RunForwarding({self, "dataset", "make", "--task", task.name},
                                     /*capture_stderr=*/true, &error, nullptr);
      if (code != 0)
        Fail("cannot make the {} dataset: {}", task.name,
             error.empty() ? fmt::format("dataset make exited with {}", code) : error);
    }
  }

  // --- 3. planners (cached) ---
  std::map<std::string, PretrainRecord> pretrained;
  if (to_run > 0)
    for (const std::string& kind : kinds) {
      const std::vector<std::string> argv = {
          self,    "pretrain",    "--task",    task.name,
          "--planner", kind,      "--updates", std::to_string(preset.planner_updates),
          "--seed",    "0",       "--threads", std::to_string(cores),
          "--progress", a.progress};
      fmt::print("planner {}: {} (cached by dataset and config)\n", kind, CommandLine(argv));
      std::fflush(stdout);
      std::string error, output;
      Stopwatch watch;
      const int code = RunForwarding(argv, /*capture_stderr=*/false, &error, &output);
      if (code != 0)
        Fail("pretraining the {} planner for {} failed (exit {}; its error is on the line above)",
             kind, task.name, code);
      PretrainRecord rec{kind, preset.planner_updates, watch.Seconds(), CommandLine(argv)};
      const std::string record_path = fmt::format("{}/pretrain-{}.json", task_dir, kind);
      if (output.find("already cached") != std::string::npos) {
        rec.wall_s = -1;  // keep the time of the run that trained it, if it wrote here
        if (fs::exists(record_path)) {
          const auto j = nlohmann::json::parse(ReadFile(record_path), nullptr, false);
          if (!j.is_discarded() && j.value("updates", int64_t{0}) == rec.updates)
            rec.wall_s = j.value("wall_s", -1.0);
        }
      }
      WriteFileAtomic(record_path, rec.ToJson());
      pretrained[kind] = rec;
    }

  // --- 4. cells ---
  for (Cell& c : cells)
    c.state = c.state == Cell::State::kFinished ? Cell::State::kDone : Cell::State::kWaiting;
  struct sigaction stop {}, old_int {}, old_term {};
  stop.sa_handler = OnStopSignal;
  sigemptyset(&stop.sa_mask);
  ::sigaction(SIGINT, &stop, &old_int);
  ::sigaction(SIGTERM, &stop, &old_term);
  Display display(mode, fmt::format("{} {}", task.name, preset.name));
  auto launch = [&](Cell& c) {
    if (c.replace) fs::remove_all(c.dir);
    MakeDirs(c.dir);
    c.start_steps = c.steps = LatestCheckpoint(c.dir);
    const std::string kind = online::PlannerName(c.method->planner);
    if (pretrained.count(kind)) WriteFileAtomic(c.dir + "/pretrain.json", pretrained[kind].ToJson());
    std::vector<std::string> argv = {self,
                                     "train",
                                     "--task",
                                     task.name,
                                     "--method",
                                     c.method->cli_name,
                                     "--seed",
                                     std::to_string(c.seed),
                                     "--steps",
                                     std::to_string(c.total_steps),
                                     "--eval-every",
                                     std::to_string(eval_every),
                                     "--eval-episodes",
                                     std::to_string(preset.eval_episodes),
                                     "--checkpoint-every",
                                     std::to_string(preset.checkpoint_every),
                                     "--threads",
                                     std::to_string(threads),
                                     "--run-dir",
                                     c.dir,
                                     "--progress",
                                     "never",
                                     "--preset",
                                     preset.name,
                                     "--commit",
                                     commit};
    if (c.method->planner != online::PlannerKind::kNone) {
      argv.insert(argv.end(), {"--planner-updates", std::to_string(preset.planner_updates)});
    }
    const std::string log = c.dir + "/train.log";
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) Fail("cannot write {}: {}", log, std::strerror(errno));
    const std::string line = "$ " + CommandLine(argv) + "\n";
    if (::write(fd, line.data(), line.size()) < 0) {
    }
    c.pid = Spawn(argv, fd, fd, /*own_group=*/true);
    ::close(fd);
    c.clock.Restart();
    c.state = Cell::State::kRunning;
    display.Event(fmt::format("started  {} seed {}{}", c.method->report_name, c.seed,
                              c.start_steps > 0 ? fmt::format(" (resuming at step {})",
                                                              c.start_steps)
                                                : ""));
  };

  size_t next = 0;
  int running = 0;
  while (true) {
    if (g_stop) break;
    while (running < jobs) {
      while (next < cells.size() && cells[next].state != Cell::State::kWaiting) ++next;
      if (next == cells.size()) break;
      launch(cells[next]);
      ++running;
    }
    if (running == 0) break;
    for (Cell& c : cells) {
      if (c.state != Cell::State::kRunning) continue;
      int status = 0;
      const pid_t r = ::waitpid(c.pid, &status, WNOHANG);
      ReadCellProgress(c);
      if (r != c.pid) continue;
      --running;
      const int code = ExitCode(status);
      if (code == 0) {
        c.state = Cell::State::kDone;
        display.Event(fmt::format("finished {} seed {}: {} env steps in {}{}",
                                  c.method->report_name, c.seed, c.steps,
                                  FormatDuration(c.clock.Seconds()),
                                  std::isfinite(c.score)
                                      ? fmt::format(", last eval score {:.1f}", c.score)
                                      : ""));
      } else {
        c.state = Cell::State::kFailed;
        c.error = LastLogLine(c.dir + "/train.log");
        display.Event(fmt::format("FAILED   {} seed {} (exit {}): {}", c.method->report_name,
                                  c.seed, code, c.error));
      }
    }
    display.Draw(cells, eval_every);
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  if (g_stop) {
    int stopped = 0;
    for (Cell& c : cells)
      if (c.state == Cell::State::kRunning) {
        ::kill(-c.pid, SIGTERM);
        ++stopped;
      }
    for (Cell& c : cells)
      if (c.state == Cell::State::kRunning) {
        int status = 0;
        while (::waitpid(c.pid, &status, 0) < 0 && errno == EINTR) {
        }
        c.state = Cell::State::kWaiting;
      }
    display.Clear();
    std::string again = CommandLine(raw_argv);
    if (!a.resume) again += " --resume";
    fmt::print(
        "stopped: {} running run(s) stopped at their last checkpoint; `{}` continues where they "
        "left off\n",
        stopped, again);
    std::fflush(stdout);
    std::exit(130);
  }
  ::sigaction(SIGINT, &old_int, nullptr);
  ::sigaction(SIGTERM, &old_term, nullptr);
  display.Draw(cells, eval_every, /*force=*/true);
  display.Clear();

  // --- 5. report over this invocation's run folders ---
  std::vector<std::string> dirs;
  for (const Cell& c : cells)
    if (fs::exists(c.dir + "/progress.csv")) dirs.push_back(c.dir);
  std::vector<const Cell*> failed;
  for (const Cell& c : cells)
    if (c.state == Cell::State::kFailed) failed.push_back(&c);
  if (!dirs.empty()) {
    reports::ReportOptions o;
    o.out_dir = task_dir + "/report";
    o.title = fmt::format("afbench run --task {}", task.name);
    o.command = CommandLine(raw_argv);
    const reports::ReportData data = reports::LoadRunFolders(dirs);
    if (!data.runs.empty()) {
      reports::WriteReport(data, o);
      // The headline numbers on the terminal.
      const bool scored = task.ref_max > task.ref_min;
      const auto sums = reports::Summaries(
          data.rows, scored ? reports::kReportEvalScore : reports::kReportEvalReturn, o.last_k);
      fmt::print("\n{} after {} env steps ({}, mean ± std over seeds of the last {} evaluations):\n",
                 task.name, steps, scored ? "normalized score" : "return", o.last_k);
      for (const auto* m : methods)
        for (const auto& s : sums)
          if (s.method == m->report_name)
            fmt::print("  {:<14} {:>7.1f} ± {:<6.1f} (best {:.1f}, AUC {:.1f}; {} seeds)\n",
                       s.method, s.final_value.mean, s.final_value.std, s.best.mean, s.auc.mean,
                       s.seeds.size());
      fmt::print("report: {}/summary.md, timing.md, curves-{}.svg{}\n", o.out_dir, task.name,
                 task.family == "locomotion" ? "" : fmt::format(", trajectories-{}.svg", task.name));
    }
  }
  if (!failed.empty())
    Fail("{} of {} runs failed; first: {} seed {}: {} (log: {}/train.log)", failed.size(),
         cells.size(), failed[0]->method->report_name, failed[0]->seed, failed[0]->error,
         failed[0]->dir);
}

}  // namespace

void AddRunCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "run",
      "Run one task end to end: dataset, planner pretraining, every (method, seed), report");
  auto a = std::make_shared<RunArgs>();
  cmd->add_option("--task", a->task, "Task name (see `afbench list`)")->required();
  cmd->add_option("--methods", a->methods,
                  "all (every method this build has) or a list: sac,af-guide,af-guide-sac,"
                  "af-guide-imi,af-guide-tt (default: the preset's set, see `afbench list`)");
  cmd->add_option("--seeds", a->seeds, "Seeds: a range 0-3 or a list 0,2 (default: the preset's)");
  cmd->add_option("--preset", a->preset, "Budget: smoke | quick | paper (see `afbench list`)")
      ->capture_default_str();
  cmd->add_option("--steps", a->steps, "Env steps per run (default: the preset's for the task)");
  cmd->add_option("--out", a->out, "Folder for run folders and the report")->capture_default_str();
  cmd->add_option("--jobs", a->jobs, "Runs at a time (default: one per core)");
  cmd->add_flag("--resume", a->resume, "Continue unfinished run folders from their checkpoints");
  cmd->add_flag("--force", a->force, "Start existing run folders over (finished ones too)");
  cmd->add_option("--progress", a->progress, "auto | always | never")->capture_default_str();
  cmd->callback([a, cmd] {
    a->seeds_given = cmd->count("--seeds") > 0;
    // The command as typed (defaults left out), for the report and the resume hint.
    std::vector<std::string> argv = {"afbench", "run", "--task", a->task};
    if (!a->methods.empty()) argv.insert(argv.end(), {"--methods", a->methods});
    if (a->seeds_given) argv.insert(argv.end(), {"--seeds", a->seeds});
    if (a->preset != "quick") argv.insert(argv.end(), {"--preset", a->preset});
    if (a->steps > 0) argv.insert(argv.end(), {"--steps", std::to_string(a->steps)});
    if (a->out != "runs") argv.insert(argv.end(), {"--out", a->out});
    if (a->jobs > 0) argv.insert(argv.end(), {"--jobs", std::to_string(a->jobs)});
    if (a->progress != "auto") argv.insert(argv.end(), {"--progress", a->progress});
    if (a->resume) argv.push_back("--resume");
    RunCommand(*a, argv);
  });
}

}  // namespace afb::cli
