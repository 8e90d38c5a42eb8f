#include "suite/runner.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <poll.h>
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
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <thread>

#include "algos/planners/planner_cache.h"
#include "algos/planners/planner_kinds.h"
#include "algos/planners/pretrain_state.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/stop_signals.h"
#include "datasets/action_free_view.h"
#include "datasets/cache.h"
#include "envs/env_spec.h"
#include "reports/aggregate.h"
#include "reports/metric_sink.h"
#include "reports/report.h"

namespace afb::runner {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// Arguments

std::vector<int> ParseNumberList(const std::string& spec, const std::string& flag,
                                 const std::string& noun) {
  auto bad = [&](const std::string& why) -> std::vector<int> {
    Fail("bad {} '{}': {}; use a range like 0-3 or a list like 0,2", flag, spec, why);
  };
  auto number = [&](const std::string& s) {
    if (s.empty() || s.size() > 6 || s.find_first_not_of("0123456789") != std::string::npos)
      bad(fmt::format("'{}' is not a {} (0 or more)", s, noun));
    return std::stoi(s);
  };
  if (spec.empty()) bad("empty");
  std::set<int> numbers;
  size_t start = 0;
  while (start <= spec.size()) {
    const size_t comma = spec.find(',', start);
    const std::string part =
        spec.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const size_t dash = part.find('-');
    if (dash == std::string::npos) {
      if (!numbers.insert(number(part)).second) bad(fmt::format("{} {} twice", noun, part));
    } else {
      const int lo = number(part.substr(0, dash)), hi = number(part.substr(dash + 1));
      if (lo > hi) bad(fmt::format("range {} runs backwards", part));
      for (int s = lo; s <= hi; ++s)
        if (!numbers.insert(s).second) bad(fmt::format("{} {} twice", noun, s));
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return {numbers.begin(), numbers.end()};
}

std::string Unavailable(const online::MethodSpec& /*m*/) { return ""; }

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

ProgressBar::Mode ParseProgressMode(const std::string& s) {
  if (s == "auto") return ProgressBar::Mode::kAuto;
  if (s == "always") return ProgressBar::Mode::kAlways;
  if (s == "never") return ProgressBar::Mode::kNever;
  Fail("--progress must be auto, always or never (got '{}')", s);
}

std::vector<std::string> PlannerKinds(const std::vector<const online::MethodSpec*>& methods) {
  std::set<std::string> kinds;
  for (const auto* m : methods)
    if (m->planner != online::PlannerKind::kNone) kinds.insert(online::PlannerName(m->planner));
  return {kinds.begin(), kinds.end()};
}

bool TtFlags::Any() const { return !First().empty(); }

std::string TtFlags::First() const {
  for (size_t i = 0; i < values.size(); ++i)
    if (values[i]) return kTtSearchFields[i].flag;
  return "";
}

TtSearch TtFlags::Resolve(const TtSearch& base) const {
  TtSearch s = base;
  for (size_t i = 0; i < values.size(); ++i)
    if (values[i]) kTtSearchFields[i].set(s, *values[i]);
  s.Validate();
  return s;
}

TtSearch TtFlags::ResolveFor(const TtSearch& base, const TaskSpec& task) const {
  const TtSearch s = Resolve(base);
  const planners::TtConfig model = planners::DefaultTtPretrainConfig(task).model;
  s.CheckModel(model.context_len, model.bins, fmt::format("the {} tt planner's model", task.name));
  return s;
}

void TtFlags::CheckUsed(const std::vector<const online::MethodSpec*>& methods) const {
  if (!Any()) return;
  for (const auto* m : methods)
    if (m->planner == online::PlannerKind::kTrajectory) return;
  Fail(
      "{} sets AF-Guide[TT]'s beam search, but af-guide-tt is not among the methods "
      "(--methods all or a list with af-guide-tt runs it)",
      First());
}

// ---------------------------------------------------------------------------------------------
// Child processes

std::string SelfPath() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) Fail("cannot find the afbench binary (/proc/self/exe): {}", ec.message());
  return p.string();
}

void AppendSelectionFlags(std::vector<std::string>* argv, const std::string& methods,
                          const std::string& seeds, bool seeds_given, const std::string& preset,
                          int64_t steps, const TtFlags& tt) {
  if (!methods.empty()) argv->insert(argv->end(), {"--methods", methods});
  if (seeds_given) argv->insert(argv->end(), {"--seeds", seeds});
  if (preset != "quick") argv->insert(argv->end(), {"--preset", preset});
  if (steps > 0) argv->insert(argv->end(), {"--steps", std::to_string(steps)});
  for (size_t i = 0; i < tt.values.size(); ++i)
    if (tt.values[i])
      argv->insert(argv->end(), {kTtSearchFields[i].flag, std::to_string(*tt.values[i])});
}

std::string CommandLine(const std::vector<std::string>& argv) {
  std::string s = "afbench";
  for (size_t i = 1; i < argv.size(); ++i) s += " " + argv[i];
  return s;
}

pid_t Spawn(const std::vector<std::string>& argv, int stdout_fd, int stderr_fd, bool own_group) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) Fail("cannot start {}: {}", CommandLine(argv), std::strerror(errno));
  if (pid == 0) {
    sigset_t none;  // a parent's StopSignals blocks the stop signals; its child takes them again
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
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

int ExitCode(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

int WaitChild(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return ExitCode(status);
}

int WaitChildPassingStops(pid_t pid) {
  int status = 0;
  bool forwarded = false;
  for (pid_t r; (r = ::waitpid(pid, &status, WNOHANG)) == 0 || (r < 0 && errno == EINTR);) {
    if (StopSignals::Requested() && !forwarded) {
      ::kill(pid, SIGTERM);
      forwarded = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return ExitCode(status);
}

int RunForwarding(const std::vector<std::string>& argv, bool capture_stderr,
                  std::string* error_line, std::string* output, int* stop_signal) {
  std::optional<StopSignals> forward;
  if (stop_signal != nullptr) forward.emplace();
  int fds[2];
  if (::pipe(fds) != 0) Fail("pipe: {}", std::strerror(errno));
  const pid_t pid = Spawn(argv, fds[1], capture_stderr ? fds[1] : -1, /*own_group=*/false);
  ::close(fds[1]);
  bool forwarded = false;
  auto pass_on = [&] {
    if (forward && StopSignals::Requested() && !forwarded) {
      ::kill(pid, SIGTERM);
      forwarded = true;
    }
  };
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
  for (;;) {
    // with stops passed on: wait for output at most 0.2 s at a time, so none is missed
    if (forward) {
      pass_on();
      pollfd p{fds[0], POLLIN, 0};
      const int ready = ::poll(&p, 1, 200);
      if (ready == 0 || (ready < 0 && errno == EINTR)) continue;
    }
    n = ::read(fds[0], buf, sizeof(buf));
    if (n == 0) break;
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
  if (!forward) return WaitChild(pid);
  // the child may still be saving: a stop not passed on yet goes on to it until it ends
  const int code = forwarded ? WaitChild(pid) : WaitChildPassingStops(pid);
  *stop_signal = StopSignals::Signal();
  return code;
}

std::string FindOnPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  if (!path) return "";
  const std::string p = path;
  size_t start = 0;
  while (start <= p.size()) {
    const size_t colon = p.find(':', start);
    const std::string dir =
        p.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
    std::string full = (dir.empty() ? std::string(".") : dir) + "/" + program;
    if (::access(full.c_str(), X_OK) == 0 && !fs::is_directory(full)) return full;
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  return "";
}

int RunCaptured(const std::vector<std::string>& argv, std::string* out, std::string* err) {
  std::vector<std::string> args = argv;
  const std::string full = args[0].find('/') == std::string::npos ? FindOnPath(args[0]) : args[0];
  if (full.empty()) {
    if (err) *err = args[0] + ": not found on PATH";
    return 127;
  }
  args[0] = full;
  // stdout and stderr through two temporary files (no pipe juggling, no deadlock)
  char out_name[] = "/tmp/afb_out_XXXXXX", err_name[] = "/tmp/afb_err_XXXXXX";
  const int out_fd = ::mkstemp(out_name), err_fd = ::mkstemp(err_name);
  if (out_fd < 0 || err_fd < 0) Fail("cannot create a temporary file: {}", std::strerror(errno));
  ::unlink(out_name);
  ::unlink(err_name);
  const pid_t pid = Spawn(args, out_fd, err_fd, /*own_group=*/false);
  const int code = WaitChild(pid);
  auto slurp = [](int fd, std::string* s) {
    if (s) {
      s->clear();
      ::lseek(fd, 0, SEEK_SET);
      char buf[4096];
      ssize_t n;
      while ((n = ::read(fd, buf, sizeof(buf))) > 0) s->append(buf, n);
    }
    ::close(fd);
  };
  slurp(out_fd, out);
  slurp(err_fd, err);
  return code;
}

// ---------------------------------------------------------------------------------------------
// A cell

int64_t CellSpec::EvalEvery() const { return std::min(preset->eval_every, total_steps); }

CellSpec MakeCell(const TaskSpec& task, const online::MethodSpec& method, int seed,
                  const Preset& preset, int64_t steps, const std::string& task_dir) {
  CellSpec c;
  c.task = &task;
  c.method = &method;
  c.seed = seed;
  c.preset = &preset;
  c.total_steps = steps > 0 ? steps : PresetSteps(preset, task);
  c.task_dir = task_dir;
  c.dir = fmt::format("{}/{}/seed-{}", task_dir, method.cli_name, seed);
  c.tt_search = preset.tt_search;
  return c;
}

FolderCheck InspectRunFolder(const CellSpec& c) {
  FolderCheck check;
  const std::string path = c.dir + "/config.json";
  if (!fs::exists(path)) return check;
  const online::OnlineConfig want = CellConfig(c, "");
  try {
    const online::OnlineConfig have = online::OnlineConfig::FromJson(ReadFile(path), path);
    if (!online::SameRun(have, want)) {
      // the first setting that differs, as config.json spells it
      const auto a = nlohmann::ordered_json::parse(have.Identity());
      const auto b = nlohmann::ordered_json::parse(want.Identity());
      for (const auto& [key, value] : b.items())
        if (!a.contains(key) || a[key] != value) {
          check.differs = fmt::format("{} {} (this run: {})", key,
                                      a.contains(key) ? a[key].dump() : "none", value.dump());
          break;
        }
      if (check.differs.empty()) check.differs = "a different config";
    }
  } catch (const Error& e) {
    check.differs = e.what();
  }
  if (!check.differs.empty()) {
    check.state = FolderCheck::State::kDifferent;
    return check;
  }
  check.checkpoint = reports::LatestCheckpointStep(c.dir);
  check.state = reports::RunFolderFinished(c.dir, c.total_steps) ? FolderCheck::State::kFinished
                                                                 : FolderCheck::State::kPartial;
  return check;
}

std::string LastLogLine(const std::string& path) {
  const std::string name = fs::path(path).filename().string();
  if (!fs::exists(path)) return "no " + name;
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
  return last.empty() ? name + " is empty" : last;
}

std::vector<std::string> TrainArgv(const CellSpec& c, int threads, const std::string& commit,
                                   const std::string& self) {
  return {self,         "train", "--run-dir", c.dir, "--threads", std::to_string(threads),
          "--progress", "never", "--commit",  commit};
}

namespace {
// The train settings a sweep may set: key (the train flag without its dashes), the values
// `afbench train` accepts for it (for the message), the check, and where it goes in the config.
struct Settable {
  const char* key;
  const char* range;
  std::function<bool(const std::string&)> ok;
  std::function<void(online::OnlineConfig&, const std::string&)> apply;
};
bool WholeIn(const std::string& s, int64_t lo, int64_t hi) {
  size_t used = 0;
  int64_t v = 0;
  try {
    v = std::stoll(s, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == s.size() && v >= lo && v <= hi;
}
bool Finite(const std::string& s, bool nonzero) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == s.size() && std::isfinite(v) && (!nonzero || v != 0);
}
const std::vector<Settable>& SettableTable() {
  static const std::vector<Settable> kTable = {
      {"train-every", "a whole number from 1 to 1000",
       [](const std::string& s) { return WholeIn(s, 1, 1000); },
       [](online::OnlineConfig& c, const std::string& s) { c.train_every = std::stoi(s); }},
      {"learning-starts", "a whole number from 0 to 10000000000",
       [](const std::string& s) { return WholeIn(s, 0, 10000000000); },
       [](online::OnlineConfig& c, const std::string& s) { c.learning_starts = std::stoll(s); }},
      {"batch-size", "a whole number from 1 to 1000000",
       [](const std::string& s) { return WholeIn(s, 1, 1000000); },
       [](online::OnlineConfig& c, const std::string& s) { c.batch_size = std::stoi(s); }},
      {"buffer-size", "a whole number from 0 to 10000000000 (0: the run's steps)",
       [](const std::string& s) { return WholeIn(s, 0, 10000000000); },
       [](online::OnlineConfig& c, const std::string& s) { c.buffer_size = std::stoll(s); }},
      {"num-envs", "a whole number from 1 to 4096",
       [](const std::string& s) { return WholeIn(s, 1, 4096); },
       [](online::OnlineConfig& c, const std::string& s) { c.num_envs = std::stoi(s); }},
      {"beta", "a finite number", [](const std::string& s) { return Finite(s, false); },
       [](online::OnlineConfig& c, const std::string& s) { c.beta = std::stod(s); }},
      {"target-entropy", "a finite, non-zero number",
       [](const std::string& s) { return Finite(s, true); },
       [](online::OnlineConfig& c, const std::string& s) { c.target_entropy = std::stod(s); }},
      {"init", "torch or orthogonal",
       [](const std::string& s) { return s == "torch" || s == "orthogonal"; },
       [](online::OnlineConfig& c, const std::string& s) { c.init = s; }},
      {"planner-checkpoint", "a whole number from 0 (the best) to 100000000",
       [](const std::string& s) { return WholeIn(s, 0, 100000000); },
       [](online::OnlineConfig& c, const std::string& s) { c.planner_checkpoint = std::stoll(s); }},
      {"planner-seed", "a whole number from 0 to 1000000000",
       [](const std::string& s) { return WholeIn(s, 0, 1000000000); },
       [](online::OnlineConfig& c, const std::string& s) { c.planner_seed = std::stoull(s); }},
      {"rtg-target", "a finite number", [](const std::string& s) { return Finite(s, false); },
       [](online::OnlineConfig& c, const std::string& s) { c.rtg_target = std::stod(s); }},
  };
  return kTable;
}
}  // namespace

std::vector<std::string> SettableTrainKeys() {
  std::vector<std::string> keys;
  for (const Settable& s : SettableTable()) keys.push_back(s.key);
  return keys;
}

void CheckTrainSetting(const std::string& key, const std::string& value) {
  for (const Settable& s : SettableTable())
    if (key == s.key) {
      if (!s.ok(value)) Fail("--set {}={}: {} must be {} (--set)", key, value, key, s.range);
      return;
    }
  Fail(
      "--set {}: not a train setting a sweep can set (it can set: {}; steps, evaluation, "
      "checkpoints and the planner budget are the preset's) (--set)",
      key, fmt::format("{}", fmt::join(SettableTrainKeys(), ", ")));
}

online::OnlineConfig CellConfig(const CellSpec& c, const std::string& commit) {
  online::OnlineConfig o;
  o.task = *c.task;
  o.method = c.method->cli_name;
  o.seed = c.seed;
  o.total_steps = c.total_steps;
  o.eval_every = c.EvalEvery();
  o.eval_episodes = c.preset->eval_episodes;
  o.checkpoint_every = c.preset->checkpoint_every;
  if (c.method->planner != online::PlannerKind::kNone)
    o.planner_updates = c.preset->planner_updates;
  o.tt_search = c.tt_search;
  o.preset = c.preset->name;
  o.commit = commit;
  o.run_dir = c.dir;
  for (const auto& [key, value] : c.train_settings) {
    CheckTrainSetting(key, value);
    for (const Settable& s : SettableTable())
      if (key == s.key) s.apply(o, value);
  }
  return o;
}

pid_t StartTrain(const CellSpec& c, int threads, const std::string& commit, const std::string& self,
                 bool own_group) {
  MakeDirs(c.dir);
  // the run contract: the child reads it back (a folder with one was checked against this cell
  // by InspectRunFolder, and keeps its own)
  if (!fs::exists(c.dir + "/config.json")) {
    const online::OnlineConfig config = CellConfig(c, commit);
    config.Validate();
    WriteFileAtomic(c.dir + "/config.json", config.ToJson());
  }
  const std::string record =
      fmt::format("{}/pretrain-{}.json", c.task_dir, online::PlannerName(c.method->planner));
  if (c.method->planner != online::PlannerKind::kNone && fs::exists(record))
    WriteFileAtomic(c.dir + "/pretrain.json", ReadFile(record));
  const std::vector<std::string> argv = TrainArgv(c, threads, commit, self);
  const std::string log = c.dir + "/train.log";
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) Fail("cannot write {}: {}", log, std::strerror(errno));
  const std::string line = "$ " + CommandLine(argv) + "\n";
  if (::write(fd, line.data(), line.size()) < 0) {
  }
  const pid_t pid = Spawn(argv, fd, fd, own_group);
  ::close(fd);
  return pid;
}

// ---------------------------------------------------------------------------------------------
// A cell's inputs

void EnsureDataset(const TaskSpec& task, const std::string& self) {
  try {
    const std::string path = data::FindDatasetFile(task.name, task.d4rl_file);
    fmt::print("dataset: {}\n", path);
  } catch (const Error&) {
    fmt::print("dataset: not found; making it with `afbench dataset make --task {}`\n", task.name);
    std::fflush(stdout);
    std::string error;
    const int code = RunForwarding({self, "dataset", "make", "--task", task.name},
                                   /*capture_stderr=*/true, &error, nullptr);
    if (code != 0)
      Fail("cannot make the {} dataset: {}", task.name,
           error.empty() ? fmt::format("dataset make exited with {}", code) : error);
  }
}

std::string PretrainRecord::ToJson() const {
  nlohmann::ordered_json j;
  j["planner"] = planner;
  j["updates"] = updates;
  j["wall_s"] = wall_s;
  j["timed_from_update"] = timed_from;
  j["command"] = command;
  return j.dump(2) + "\n";
}

namespace {
// The pretraining a run or sweep asks of `afbench pretrain` under `preset`: the preset's update
// count, seed 0. Its command line and the status note's cache key both come from here.
planners::PretrainRequest RunPretrainRequest(const Preset& preset) {
  return {.updates = preset.planner_updates, .seed = 0, .threads = 1, .state = {}};
}
}  // namespace

PretrainRecord PretrainPlanner(const TaskSpec& task, const std::string& kind, const Preset& preset,
                               int threads, const std::string& progress,
                               const std::string& task_dir, const std::string& self) {
  const planners::PretrainRequest request = RunPretrainRequest(preset);
  const std::vector<std::string> argv = {self,         "pretrain",
                                         "--task",     task.name,
                                         "--planner",  kind,
                                         "--updates",  std::to_string(request.updates),
                                         "--seed",     std::to_string(request.seed),
                                         "--threads",  std::to_string(threads),
                                         "--progress", progress};
  fmt::print("planner {}: {} (cached by dataset and config)\n", kind, CommandLine(argv));
  std::fflush(stdout);
  // what the child did (cached or trained, the update it resumed at), in its own words as JSON
  const std::string call_path = fmt::format("{}/.pretrain-{}-call.json", task_dir, kind);
  std::vector<std::string> child = argv;
  child.insert(child.end(), {"--record", call_path});
  MakeDirs(task_dir);
  std::error_code ec;
  fs::remove(call_path, ec);  // one a stopped earlier call left
  std::string error;
  Stopwatch watch;
  int stop = 0;
  const int code = RunForwarding(child, /*capture_stderr=*/false, &error, nullptr, &stop);
  if (code == kExitInterrupted)
    throw Interrupted(fmt::format(
        "pretraining the {} planner for {} stopped{}; its training state is kept and running "
        "this again resumes it",
        kind, task.name, stop != 0 ? fmt::format(" by signal {}", stop) : std::string()));
  if (code != 0 && stop != 0)  // the child met the stop before its training began
    throw Interrupted(fmt::format(
        "pretraining the {} planner for {} stopped by signal {} before its training began; "
        "running this again starts it",
        kind, task.name, stop));
  if (code != 0)
    Fail("pretraining the {} planner for {} failed (exit {}; its error is on the line above)", kind,
         task.name, code);
  const auto call = nlohmann::json::parse(
      fs::exists(call_path) ? ReadFile(call_path) : std::string(), nullptr, false);
  fs::remove(call_path, ec);
  if (!call.is_object() || !call.contains("cached") || !call.contains("resumed_from_update"))
    Fail("pretraining the {} planner for {} left no readable record of what it did ({})", kind,
         task.name, call_path);
  PretrainRecord rec{.planner = kind,
                     .updates = request.updates,
                     .wall_s = watch.Seconds(),
                     .timed_from = call["resumed_from_update"].get<int64_t>(),
                     .command = CommandLine(argv)};
  const std::string record_path = fmt::format("{}/pretrain-{}.json", task_dir, kind);
  if (call["cached"].get<bool>()) {
    // keep the record of the run that trained it, if it wrote here: its time and its command
    rec.wall_s = -1;
    if (fs::exists(record_path)) {
      const auto j = nlohmann::json::parse(ReadFile(record_path), nullptr, false);
      if (!j.is_discarded() && j.value("planner", "") == kind &&
          j.value("updates", int64_t{0}) == rec.updates) {
        rec.wall_s = j.value("wall_s", -1.0);
        rec.timed_from = j.value("timed_from_update", int64_t{0});
        if (rec.wall_s >= 0) rec.command = j.value("command", rec.command);
      }
    }
  }
  WriteFileAtomic(record_path, rec.ToJson());
  if (stop != 0)  // the planner was done before the signal reached it: the stop is ours
    throw Interrupted(fmt::format("stopped by signal {} once the {} planner for {} was pretrained",
                                  stop, kind, task.name));
  return rec;
}

std::string PretrainPlannerFile(const TaskSpec& task, const std::string& kind,
                                const Preset& preset) {
  const planners::PlannerKind& k = planners::FindPlannerKind(kind);
  const data::ActionFreeView view = data::ReadActionFreeView(
      data::FindDatasetFile(task.name, task.d4rl_file), envs::MakeEnvSpec(task.env).obs_dim);
  return planners::CachedPlannerPath(task, k, view, RunPretrainRequest(preset));
}

std::string PretrainProgressNote(const std::string& planner_file, const Preset& preset) {
  const std::optional<int64_t> update =
      planners::SavedPretrainUpdate(planners::PretrainStatePath(planner_file));
  if (!update) return "";
  return fmt::format("state saved at update {} of {}", *update, RunPretrainRequest(preset).updates);
}

std::string PretrainProgressNote(const TaskSpec& task, const std::string& kind,
                                 const Preset& preset) {
  try {
    return PretrainProgressNote(PretrainPlannerFile(task, kind, preset), preset);
  } catch (const Error&) {
    return "";  // no dataset yet, or one that cannot be read: nothing to say
  }
}

// ---------------------------------------------------------------------------------------------
// Many cells

void ReadCellProgress(Cell& c) {
  const std::string path = c.spec.dir + "/progress.csv";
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

namespace {

// The step count shown between evaluations: the last logged step advanced at the last rate.
int64_t EstimatedSteps(const Cell& c) {
  if (c.state != Cell::State::kRunning || c.sps <= 0 || c.rows_mtime <= 0) return c.steps;
  const double now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const int64_t est = c.steps + static_cast<int64_t>(c.sps * std::max(0.0, now - c.rows_mtime));
  return std::min({est, c.steps + c.spec.EvalEvery(), c.spec.total_steps});
}

}  // namespace

Display::Display(ProgressBar::Mode mode, std::string label) : label_(std::move(label)) {
  tty_ = mode == ProgressBar::Mode::kAlways ||
         (mode == ProgressBar::Mode::kAuto && ::isatty(STDERR_FILENO));
  quiet_ = mode == ProgressBar::Mode::kNever;
}

void Display::Event(const std::string& line) {
  Clear();
  fmt::print("{}\n", line);
  std::fflush(stdout);
}

void Display::Draw(const std::vector<Cell>& cells, bool force) {
  const double now = clock_.Seconds();
  if (!force && now - last_draw_ < (tty_ ? 1.0 : 60.0)) return;
  last_draw_ = now;
  // overall counts, steps, rate
  int done = 0, running = 0, waiting = 0, failed = 0;
  int64_t total = 0, steps = 0, session = 0;
  double rate = 0;
  for (const Cell& c : cells) {
    total += c.spec.total_steps;
    const int64_t s = c.state == Cell::State::kDone ? c.spec.total_steps : EstimatedSteps(c);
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
      label_, done, cells.size(), running, waiting,
      failed ? fmt::format(", {} failed", failed) : "", FormatCount(steps), FormatCount(total),
      FormatCount(rate > 0 ? rate : avg), FormatDuration(now), FormatDuration(eta)));
  if (tty_)
    for (const Cell& c : cells) {
      if (c.state != Cell::State::kRunning) continue;
      const int64_t s = EstimatedSteps(c);
      const double frac = c.spec.total_steps > 0 ? double(s) / c.spec.total_steps : 0;
      std::string bar(static_cast<int>(frac * 16), '#');
      bar.resize(16, '.');
      lines.push_back(fmt::format(
          "  {:<14} seed {:<3} [{}] {:>6}/{:<6} {:>6}/s  ETA {:>6}  {}", c.label, c.spec.seed, bar,
          FormatCount(s), FormatCount(c.spec.total_steps), c.sps > 0 ? FormatCount(c.sps) : "-",
          c.sps > 0 ? FormatDuration((c.spec.total_steps - s) / c.sps) : "?",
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

void Display::Clear() {
  if (drawn_ > 0) std::fprintf(stderr, "\033[%dF\033[J", drawn_);
  drawn_ = 0;
}

bool RunCellPool(std::vector<Cell>& cells, int jobs, Display& display,
                 const std::function<pid_t(Cell&)>& launch, int* stopped) {
  *stopped = 0;
  const StopSignals stop_signals;
  auto start = [&](Cell& c) {
    if (c.replace) fs::remove_all(c.spec.dir);
    c.start_steps = c.steps = reports::LatestCheckpointStep(c.spec.dir);
    c.pid = launch(c);
    c.clock.Restart();
    c.state = Cell::State::kRunning;
    display.Event(
        fmt::format("started  {} seed {}{}", c.label, c.spec.seed,
                    c.start_steps > 0 ? fmt::format(" (resuming at step {})", c.start_steps) : ""));
  };

  size_t next = 0;
  int running = 0;
  while (true) {
    if (StopSignals::Requested()) break;
    while (running < jobs) {
      while (next < cells.size() && cells[next].state != Cell::State::kWaiting) ++next;
      if (next == cells.size()) break;
      start(cells[next]);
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
        display.Event(fmt::format(
            "finished {} seed {}: {} env steps in {}{}", c.label, c.spec.seed, c.steps,
            FormatDuration(c.clock.Seconds()),
            std::isfinite(c.score) ? fmt::format(", last eval score {:.1f}", c.score) : ""));
      } else {
        c.state = Cell::State::kFailed;
        c.error = LastLogLine(c.log.empty() ? c.spec.dir + "/train.log" : c.log);
        display.Event(
            fmt::format("FAILED   {} seed {} (exit {}): {}", c.label, c.spec.seed, code, c.error));
      }
    }
    display.Draw(cells);
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  if (StopSignals::Requested()) {
    for (Cell& c : cells)
      if (c.state == Cell::State::kRunning) {
        ::kill(-c.pid, SIGTERM);
        ++*stopped;
      }
    for (Cell& c : cells)
      if (c.state == Cell::State::kRunning) {
        WaitChild(c.pid);
        c.state = Cell::State::kWaiting;
      }
    display.Clear();
    return false;
  }
  display.Draw(cells, /*force=*/true);
  display.Clear();
  return true;
}

}  // namespace afb::runner
