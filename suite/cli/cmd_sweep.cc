// afbench sweep: tasks x methods x seeds, one (task, method, seed) cell per unit of work, on
// this machine's cores (--backend local) or as Slurm job arrays (--backend slurm).
//
// A sweep folder holds
//   sweep.json                     the manifest: afbench version, commit, preset, the cells (index,
//                                  task, method, seed, run folder) and the pretraining jobs
//   <task>/<method>/seed-<k>/      run folders, laid out as by `afbench run --out`
//   <task>/pretrain-<kind>.json    planner pretraining records
//   state/cell-<i>.json            per-cell state: running (host, pid, job), done, failed,
//   interrupted logs/                          the output of each cell / pretraining job slurm/ the
//   sbatch scripts and jobs.json (slurm backend) report/                        `afbench report`
//   over the run folders
//
// Every cell runs as `afbench sweep cell DIR --index i`, which reads the manifest and runs the
// cell through suite/runner.h like `afbench run` does: a complete run folder is skipped, a
// checkpointed one resumed, anything else started. Planner pretraining for each (task, planner
// kind) is `afbench sweep pretrain DIR --index j` (dataset made first if missing), run before
// the cells needing it. Running the same sweep command again, or `afbench sweep resubmit DIR`,
// runs only the cells that are not complete.
#include <fcntl.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <signal.h>
#include <sys/file.h>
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
#include "core/provenance.h"
#include "reports/report.h"
#include "suite/cli/commands.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/timer.h"
#include "suite/presets.h"
#include "suite/runner.h"
#include "datasets/tasks.h"

namespace afb::cli {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

constexpr int kManifestFormat = 1;

// ---------------------------------------------------------------------------------------------
// The manifest

struct SlurmOptions {
  std::string partition, time, mem;  // "" = the cluster's default
  int cpus_per_task = 1;
};

struct PretrainJob {
  std::string task, planner;  // planner kind: afdt | imi | tt
};

struct SweepCell {
  std::string task, method;  // task and method CLI names
  int seed = 0;
  int64_t total_steps = 0;
  std::string dir;    // run folder, relative to the sweep folder
  int pretrain = -1;  // index of the pretraining job it needs, -1: none
};

struct Manifest {
  int format = kManifestFormat;
  std::string version = AFB_VERSION, commit, name, created, command;
  std::string preset;
  int64_t steps = 0;  // --steps (0: the preset's per task)
  TtSearch tt_search;  // the af-guide-tt cells' beam search (the preset's, --tt-* over it)
  // train settings over the preset's for every cell (--set key=value), in the order given
  std::vector<std::pair<std::string, std::string>> set;
  std::vector<std::string> tasks, methods;
  std::vector<int> seeds;
  std::string backend;
  SlurmOptions slurm;
  std::vector<PretrainJob> pretrain;
  std::vector<SweepCell> cells;

  std::string ToJson() const {
    json j;
    j["format"] = format;
    j["afbench_version"] = version;
    j["commit"] = commit;
    j["name"] = name;
    j["created"] = created;
    j["command"] = command;
    j["preset"] = preset;
    j["steps"] = steps;
    json tt;
    for (const TtSearchField& f : kTtSearchFields) tt[f.key] = tt_search.*f.member;
    j["tt_search"] = tt;
    json settings = json::object();
    for (const auto& [k, v] : set) settings[k] = v;
    j["set"] = settings;
    j["tasks"] = tasks;
    j["methods"] = methods;
    j["seeds"] = seeds;
    j["backend"] = backend;
    j["slurm"] = {{"partition", slurm.partition},
                  {"time", slurm.time},
                  {"mem", slurm.mem},
                  {"cpus_per_task", slurm.cpus_per_task}};
    j["pretrain"] = json::array();
    for (size_t i = 0; i < pretrain.size(); ++i)
      j["pretrain"].push_back(
          {{"index", i}, {"task", pretrain[i].task}, {"planner", pretrain[i].planner}});
    j["cells"] = json::array();
    for (size_t i = 0; i < cells.size(); ++i) {
      const SweepCell& c = cells[i];
      j["cells"].push_back({{"index", i},
                            {"task", c.task},
                            {"method", c.method},
                            {"seed", c.seed},
                            {"total_steps", c.total_steps},
                            {"dir", c.dir},
                            {"pretrain", c.pretrain}});
    }
    return j.dump(2) + "\n";
  }
};

std::string ManifestPath(const std::string& dir) { return dir + "/sweep.json"; }

// A cell's run folder is a folder inside the sweep folder: sweep.json can be edited by hand, and
// `sweep cell` writes (and `status` reads) whatever folder it names. Checked lexically: relative,
// no `..` component, and still inside once normalised ("a/./b" is fine, "." is the sweep folder).
void CheckCellDir(const std::string& manifest, size_t i, const std::string& dir) {
  const fs::path p(dir);
  bool inside = !dir.empty() && p.is_relative() && !p.has_root_name() && !p.has_root_directory();
  for (const fs::path& part : p) inside = inside && part != "..";
  const fs::path normal = p.lexically_normal();
  inside = inside && !normal.empty() && normal != "." && *normal.begin() != "..";
  if (!inside)
    Fail(
        "{}: cell {} has dir {}, which is not a folder inside the sweep folder (it must be a "
        "relative path without .. components)",
        manifest, i, json(dir).dump());  // (JSON-escaped: one line whatever it holds)
}

// Reads DIR/sweep.json; a manifest of another afbench version or format is refused.
Manifest LoadManifest(const std::string& dir) {
  const std::string path = ManifestPath(dir);
  if (!fs::exists(path))
    Fail("{} is not a sweep folder (no sweep.json); `afbench sweep --tasks ... --out {}` makes one",
         dir, dir);
  const json j = json::parse(ReadFile(path), nullptr, false);
  if (j.is_discarded() || !j.is_object()) Fail("{} is not readable JSON", path);
  Manifest m;
  const int format = j.value("format", -1);
  const std::string version = j.value("afbench_version", std::string("?"));
  if (format != kManifestFormat || version != AFB_VERSION)
    Fail(
        "{} was written by afbench {} (sweep format {}); this is afbench {} (format {}): "
        "continue it with that version, or start a new sweep with another --out",
        path, version, format, AFB_VERSION, kManifestFormat);
  try {
    m.commit = j.at("commit");
    m.name = j.at("name");
    m.created = j.at("created");
    m.command = j.at("command");
    m.preset = j.at("preset");
    m.steps = j.at("steps");
    // (a manifest from before the field: the preset's search, as its cells were then run)
    m.tt_search = FindPreset(m.preset).tt_search;
    if (j.contains("tt_search"))
      for (const TtSearchField& f : kTtSearchFields)
        m.tt_search.*f.member = j.at("tt_search").at(f.key).get<int>();
    if (j.contains("set"))  // (none before the field)
      for (const auto& [k, v] : j.at("set").items()) {
        runner::CheckTrainSetting(k, v.get<std::string>());  // a hand edit is checked too
        m.set.emplace_back(k, v.get<std::string>());
      }
    m.tasks = j.at("tasks").get<std::vector<std::string>>();
    m.methods = j.at("methods").get<std::vector<std::string>>();
    m.seeds = j.at("seeds").get<std::vector<int>>();
    m.backend = j.at("backend");
    const json& s = j.at("slurm");
    m.slurm = {s.at("partition"), s.at("time"), s.at("mem"), s.at("cpus_per_task")};
    for (const json& p : j.at("pretrain")) m.pretrain.push_back({p.at("task"), p.at("planner")});
    for (const json& c : j.at("cells"))
      m.cells.push_back({c.at("task"), c.at("method"), c.at("seed"), c.at("total_steps"),
                         c.at("dir"), c.at("pretrain")});
  } catch (const std::exception& e) {
    Fail("{}: not a sweep manifest ({})", path, e.what());
  }
  for (size_t i = 0; i < m.cells.size(); ++i) {
    CheckCellDir(path, i, m.cells[i].dir);
    const int j = m.cells[i].pretrain;
    if (j < -1 || j >= static_cast<int>(m.pretrain.size()))
      Fail("{}: cell {} names pretraining job {}, which the sweep does not have (0 to {}, or -1)",
           path, i, j, static_cast<int>(m.pretrain.size()) - 1);
  }
  return m;
}

// The runner's view of cell i.
runner::CellSpec Spec(const Manifest& m, const std::string& dir, int i) {
  const SweepCell& c = m.cells.at(i);
  const TaskSpec& task = FindTask(c.task);
  runner::CellSpec spec =
      runner::MakeCell(task, online::FindMethod(c.method), c.seed, FindPreset(m.preset),
                       c.total_steps, dir + "/" + task.name);
  spec.dir = dir + "/" + c.dir;
  spec.tt_search = m.tt_search;
  spec.train_settings = m.set;
  return spec;
}

std::string CellName(const SweepCell& c) {
  return fmt::format("{} {} seed {}", c.task, online::FindMethod(c.method).report_name, c.seed);
}

// ---------------------------------------------------------------------------------------------
// Small helpers

std::string Now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%S", std::localtime(&t));
  return buf;
}

std::string ShortHostname() {
  char buf[256] = {};
  ::gethostname(buf, sizeof(buf) - 1);
  std::string h = buf;
  return h.substr(0, h.find('.'));
}

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

int Cores() { return std::max(1, static_cast<int>(::sysconf(_SC_NPROCESSORS_ONLN))); }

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

// "0-3,5" for {0, 1, 2, 3, 5} (a Slurm --array list).
std::string Ranges(const std::vector<int>& sorted) {
  std::string s;
  for (size_t i = 0; i < sorted.size();) {
    size_t j = i;
    while (j + 1 < sorted.size() && sorted[j + 1] == sorted[j] + 1) ++j;
    if (!s.empty()) s.push_back(',');
    s.append(j == i ? std::to_string(sorted[i]) : fmt::format("{}-{}", sorted[i], sorted[j]));
    i = j + 1;
  }
  return s;
}

// Characters that mean nothing to a shell or to sbatch's #SBATCH parser: a word of only these
// needs no quotes.
constexpr const char* kPlainChars =
    "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789@%+=:,./-_";

bool IsPlain(const std::string& s) {
  return !s.empty() && s.find_first_not_of(kPlainChars) == std::string::npos;
}

// One shell word: single-quoted unless plain, a ' inside as '\''.
std::string ShellQuote(const std::string& s) {
  if (IsPlain(s)) return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The last non-empty line of a program's output.
std::string LastLine(const std::string& text) {
  std::string last;
  size_t start = 0;
  while (start < text.size()) {
    size_t nl = text.find('\n', start);
    if (nl == std::string::npos) nl = text.size();
    const std::string line = text.substr(start, nl - start);
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
    start = nl + 1;
  }
  return last;
}

// An exclusive lock on a file for the life of this process (flock; released when it dies).
// Returns false if another process holds it.
bool TryLock(const std::string& path, bool wait) {
  MakeDirs(fs::path(path).parent_path().string());
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) Fail("cannot open the lock file {}: {}", path, std::strerror(errno));
  while (::flock(fd, LOCK_EX | (wait ? 0 : LOCK_NB)) != 0) {
    if (errno == EINTR) continue;
    ::close(fd);
    return false;
  }
  return true;  // the descriptor stays open (and locked) until exit
}

// ---------------------------------------------------------------------------------------------
// Per-cell state: state/cell-<i>.json, written atomically

std::string StatePath(const std::string& dir, const std::string& kind, int i) {
  return fmt::format("{}/state/{}-{}.json", dir, kind, i);
}

json ReadState(const std::string& path) {
  if (!fs::exists(path)) return json();
  const json j = json::parse(ReadFile(path), nullptr, false);
  return j.is_discarded() ? json() : j;
}

// The fields every state has: who runs it and where.
json StateBase(const std::string& state) {
  json j;
  j["state"] = state;
  j["host"] = ShortHostname();
  j["pid"] = static_cast<int64_t>(::getpid());
  // the id squeue and scancel know it by: <array job>_<task> for an array task (its
  // SLURM_JOB_ID can equal the array's own id, which names every task)
  j["job_id"] = Env("SLURM_ARRAY_JOB_ID").empty()
                    ? Env("SLURM_JOB_ID")
                    : Env("SLURM_ARRAY_JOB_ID") + "_" + Env("SLURM_ARRAY_TASK_ID");
  j["updated"] = Now();
  return j;
}

// Slurm jobs in the queue (pending, running, completing) by squeue's %i: "12" or "12_7" for
// array task 7 (pending tasks of an array show as one "12_[3-7]" entry). squeue is asked once,
// and only when a cell has a job id to look up.
class Queue {
 public:
  // Whether squeue answered; then `Has` tells.
  bool Known() {
    Load();
    return known_;
  }
  bool Has(const std::string& job) {
    Load();
    return jobs_.count(job) > 0;
  }
  // Whether array task `task` of array job `job` waits or runs ("12_7", or in "12_[3-7,9%2]").
  bool HasTask(const std::string& job, int task) {
    Load();
    if (jobs_.count(job) || jobs_.count(fmt::format("{}_{}", job, task))) return true;
    const std::string pending = job + "_[";
    for (auto it = jobs_.lower_bound(pending); it != jobs_.end() && it->rfind(pending, 0) == 0;
         ++it) {
      std::string list = it->substr(pending.size());
      list = list.substr(0, list.find_first_of("]%"));
      try {
        for (int i : runner::ParseNumberList(list, "squeue", "task"))
          if (i == task) return true;
      } catch (const Error&) {
      }
    }
    return false;
  }

 private:
  void Load() {
    if (loaded_) return;
    loaded_ = true;
    if (runner::FindOnPath("squeue").empty()) return;
    std::string out, err;
    if (runner::RunCaptured({"squeue", "-h", "-o", "%i"}, &out, &err) != 0) return;
    known_ = true;
    size_t start = 0;
    while (start < out.size()) {
      size_t nl = out.find('\n', start);
      if (nl == std::string::npos) nl = out.size();
      if (nl > start) jobs_.insert(out.substr(start, nl - start));
      start = nl + 1;
    }
  }
  bool loaded_ = false, known_ = false;
  std::set<std::string> jobs_;
};

// Whether a `sweep cell` process with that pid runs on this machine.
bool CellProcessAlive(int64_t pid) {
  if (pid <= 0 || ::kill(static_cast<pid_t>(pid), 0) != 0) return false;
  std::string cmdline;
  try {
    cmdline = ReadFile(fmt::format("/proc/{}/cmdline", pid));
  } catch (const Error&) {
    return false;
  }
  return cmdline.find(std::string("sweep\0cell", 10)) != std::string::npos;
}

struct CellStatus {
  std::string state;  // done | running | interrupted | failed | pending
  int64_t steps = 0;
  double score = NAN;
  std::string note;
};

CellStatus StatusOf(const Manifest& m, const std::string& dir, int i, Queue& queue) {
  CellStatus s;
  const runner::CellSpec spec = Spec(m, dir, i);
  runner::Cell progress;
  progress.spec = spec;
  runner::ReadCellProgress(progress);
  s.steps = std::max(progress.steps, runner::LatestCheckpoint(spec.dir));
  s.score = progress.score;
  const runner::FolderCheck check = runner::InspectRunFolder(spec);
  if (check.state == runner::FolderCheck::State::kFinished) {
    s.state = "done";
    return s;
  }
  if (check.state == runner::FolderCheck::State::kDifferent) {
    s.state = "failed";
    s.note = "its folder holds another run: " + check.differs;
    return s;
  }
  const json st = ReadState(StatePath(dir, "cell", i));
  const std::string state = st.is_object() ? st.value("state", std::string()) : "";
  const std::string job = st.is_object() ? st.value("job_id", std::string()) : "";
  const std::string host = st.is_object() ? st.value("host", std::string()) : "";
  if (state == "running") {
    bool alive;
    if (!job.empty() && queue.Known()) {
      alive = queue.Has(job);
    } else if (host == ShortHostname()) {
      alive = CellProcessAlive(st.value("pid", int64_t{0}));
    } else {
      alive = true;
      s.note = fmt::format("on {} (cannot check from here)", host);
    }
    s.state = alive ? "running" : "interrupted";
    if (s.note.empty())
      s.note = job.empty() ? fmt::format("pid {} on {}", st.value("pid", int64_t{0}), host)
                           : fmt::format("job {} on {}", job, host);
    if (!alive) s.note += ", gone";
  } else if (state == "interrupted") {
    s.state = "interrupted";
    s.note = st.value("why", std::string("stopped"));
  } else if (state == "failed") {
    s.state = "failed";
    s.note = fmt::format("exit {}: {}; log {}", st.value("exit_code", -1),
                         st.value("error", std::string()), st.value("log", std::string()));
  } else {
    s.state = "pending";
    if (check.state == runner::FolderCheck::State::kPartial)
      s.note = fmt::format("checkpoint at step {}", check.checkpoint);
  }
  // not running, but submitted and still in the queue (waiting, or requeued)
  if (s.state != "running") {
    const std::string jobs_path = dir + "/slurm/jobs.json";
    const json jobs =
        fs::exists(jobs_path) ? json::parse(ReadFile(jobs_path), nullptr, false) : json();
    if (jobs.is_array())
      for (const json& sub : jobs) {
        const std::vector<int> cells = sub.value("cells", std::vector<int>());
        const std::string job = sub.value("cells_job", std::string());
        if (std::find(cells.begin(), cells.end(), i) != cells.end() && !job.empty() &&
            queue.HasTask(job, i)) {
          s.state = "pending";
          s.note = fmt::format("queued as job {}_{}", job, i);
        }
      }
  }
  return s;
}

// ---------------------------------------------------------------------------------------------
// The report over the sweep folder

void WriteSweepReport(const Manifest& m, const std::string& dir) {
  const std::vector<std::string> folders = reports::FindRunFolders({dir});
  if (folders.empty()) {
    fmt::print("report: no run folders with results yet\n");
    return;
  }
  reports::ReportOptions o;
  o.out_dir = dir + "/report";
  o.title = "afbench sweep " + m.name;
  o.command = m.command;
  const reports::ReportData data = reports::LoadRunFolders(folders);
  reports::WriteReport(data, o);
  fmt::print("report of {} run folders: {}/summary.md, timing.md\n", data.runs.size(), o.out_dir);
}

std::vector<std::string> ReportArgv(const Manifest& m, const std::string& dir,
                                    const std::string& self) {
  return {
      self,        "report", dir, "--out", dir + "/report", "--title", "afbench sweep " + m.name,
      "--command", m.command};
}

// ---------------------------------------------------------------------------------------------
// Submitting: the cells not complete, on this machine or through sbatch

struct SubmitOptions {
  std::string backend;  // local | slurm
  SlurmOptions slurm;
  int jobs = 0;     // local: cells at a time (0: one per core)
  int threads = 0;  // local: threads per cell and per pretraining job (0: cores / jobs)
  bool dry_run = false, wait = false;
  std::vector<int> only;  // --cells (empty: all)
  std::string progress = "auto";
};

void RunLocal(const Manifest& m, const std::string& dir, const std::vector<int>& cells,
              const std::vector<int>& pretrain, const SubmitOptions& o) {
  const std::string self = runner::SelfPath();
  const int cores = Cores();
  const int jobs =
      std::max(1, o.jobs > 0 ? o.jobs : std::min(cores, static_cast<int>(cells.size())));
  const int threads = o.threads > 0 ? o.threads : std::max(1, cores / jobs);
  const int pretrain_threads = o.threads > 0 ? o.threads : cores;
  std::vector<std::string> plan;
  for (int j : pretrain)
    plan.push_back(
        fmt::format("pretrain {} {}: {}", m.pretrain[j].task, m.pretrain[j].planner,
                    runner::CommandLine({self, "sweep", "pretrain", dir, "--index",
                                         std::to_string(j), "--threads",
                                         std::to_string(pretrain_threads)})));
  plan.push_back(
      fmt::format("cells {}, {} at a time x {} thread(s): afbench sweep cell {} "
                  "--index <i> --threads {}",
                  Ranges(cells), jobs, threads, dir, threads));
  plan.push_back("report: " + runner::CommandLine(ReportArgv(m, dir, self)));
  if (o.dry_run) {
    std::string text;
    for (const std::string& l : plan) text += l + "\n";
    WriteFileAtomic(dir + "/local-plan.txt", text);
    fmt::print("local plan (--dry-run: nothing runs; also in {}/local-plan.txt):\n", dir);
    for (const std::string& l : plan) fmt::print("  {}\n", l);
    return;
  }

  // pretraining first, one job at a time over every core
  for (size_t k = 0; k < pretrain.size(); ++k) {
    const int j = pretrain[k];
    fmt::print("{}\n", plan[k]);
    std::fflush(stdout);
    std::string error;
    const int code = runner::RunForwarding({self, "sweep", "pretrain", dir, "--index",
                                            std::to_string(j), "--threads",
                                            std::to_string(pretrain_threads)},
                                           /*capture_stderr=*/true, &error, nullptr);
    if (code != 0)
      Fail(
          "pretraining job {} ({} {}) failed: {}; no cell ran (`afbench sweep resubmit {}` "
          "tries again)",
          j, m.pretrain[j].task, m.pretrain[j].planner,
          error.empty() ? fmt::format("exit {}", code) : error, dir);
  }

  // the cells, `jobs` at a time; each an `afbench sweep cell` child logging to logs/
  std::vector<runner::Cell> pool;
  for (int i : cells) {
    runner::Cell c;
    c.spec = Spec(m, dir, i);
    c.label = fmt::format("{} {}", m.cells[i].task, c.spec.method->report_name);
    c.log = fmt::format("{}/logs/cell-{}.out", dir, i);
    c.state = runner::Cell::State::kWaiting;
    pool.push_back(std::move(c));
  }
  MakeDirs(dir + "/logs");
  runner::Display display(runner::ParseProgressMode(o.progress), "sweep " + m.name);
  auto launch = [&](runner::Cell& c) {
    const int i = cells[&c - pool.data()];
    const int fd = ::open(c.log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) Fail("cannot write {}: {}", c.log, std::strerror(errno));
    const pid_t pid = runner::Spawn({self, "sweep", "cell", dir, "--index", std::to_string(i),
                                     "--threads", std::to_string(threads)},
                                    fd, fd, /*own_group=*/true);
    ::close(fd);
    return pid;
  };
  int stopped = 0;
  if (!runner::RunCellPool(pool, jobs, display, launch, &stopped)) {
    fmt::print(
        "stopped: {} running cell(s) stopped at their last checkpoint; `afbench sweep "
        "resubmit {}` continues where they left off\n",
        stopped, dir);
    std::fflush(stdout);
    std::exit(130);
  }
  WriteSweepReport(m, dir);
  for (size_t k = 0; k < pool.size(); ++k)
    if (pool[k].state == runner::Cell::State::kFailed) {
      int failed = 0;
      for (const runner::Cell& c : pool) failed += c.state == runner::Cell::State::kFailed;
      Fail("{} of {} cells failed; first: {} (rerun it alone: afbench sweep cell {} --index {})",
           failed, pool.size(), pool[k].error, dir, cells[k]);
    }
}

// ---------------------------------------------------------------------------------------------
// The text of an sbatch script
//
// sbatch reads each #SBATCH line into words: a space ends an unquoted word and an unquoted `#`
// starts a comment, a double-quoted word holds both, and `\` escapes the next character (inside
// the quotes too). A newline ends the line, so a value holding one would cut its line short and
// could add an #SBATCH line of its own. --output is a filename pattern besides: `%a` is the
// array task, `%%` a literal `%`, and one `\` anywhere turns every replacement off.

// The argument the script body leaves to the shell, double-quoted: the array task of the job.
constexpr const char* kArrayTaskId = "$SLURM_ARRAY_TASK_ID";

// Refuses what no #SBATCH value can hold, in one line: a control character (a newline ends the
// line), a double quote (it would end the quoted value), a backslash (sbatch's escape). `what`
// names where the value came from: a flag, or a field of a sweep.json.
void CheckSbatchText(const std::string& what, const std::string& value) {
  for (char c : value)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      Fail(
          "{} has a newline or control character (only printable text can go into an #SBATCH "
          "line)",
          what);
  if (value.find('"') != std::string::npos)
    Fail(
        "{} has a double quote (\"), which cannot go into the double-quoted value of an #SBATCH "
        "line",
        what);
  if (value.find('\\') != std::string::npos)
    Fail(
        "{} has a backslash, which sbatch reads as an escape in an #SBATCH line (and which turns "
        "off %a in an --output file name)",
        what);
}

// The strings of a sweep.json that reach #SBATCH lines (it can be edited by hand).
void CheckManifestSbatchText(const Manifest& m, const std::string& dir) {
  const std::string in = " in " + ManifestPath(dir);
  CheckSbatchText("slurm.partition" + in, m.slurm.partition);
  CheckSbatchText("slurm.time" + in, m.slurm.time);
  CheckSbatchText("slurm.mem" + in, m.slurm.mem);
  CheckSbatchText("name" + in, m.name);
}

// An #SBATCH value: as it is when plain, else double-quoted (CheckSbatchText has refused what
// the quotes cannot hold).
std::string SbatchValue(const std::string& value) {
  return IsPlain(value) ? value : "\"" + value + "\"";
}

// A folder as the literal start of an --output filename pattern: each `%` doubled.
std::string PatternLiteral(const std::string& path) {
  std::string out;
  for (char c : path) out += c == '%' ? std::string("%%") : std::string(1, c);
  return out;
}

// One sbatch script: the #SBATCH header, a comment, the command. `output` is a filename
// pattern (PatternLiteral for its folder).
std::string SbatchScript(const std::string& job_name, const std::string& array,
                         const std::string& output, const SlurmOptions& s, bool requeue,
                         const std::string& comment, const std::vector<std::string>& argv) {
  std::string t = "#!/bin/bash\n";
  t += "#SBATCH --job-name=" + SbatchValue(job_name) + "\n";
  if (!array.empty()) t += "#SBATCH --array=" + array + "\n";
  t += "#SBATCH --output=" + SbatchValue(output) + "\n";
  t += "#SBATCH --open-mode=append\n";
  t += fmt::format("#SBATCH --cpus-per-task={}\n", s.cpus_per_task);
  if (!s.partition.empty()) t += "#SBATCH --partition=" + SbatchValue(s.partition) + "\n";
  if (!s.time.empty()) t += "#SBATCH --time=" + SbatchValue(s.time) + "\n";
  if (!s.mem.empty()) t += "#SBATCH --mem=" + SbatchValue(s.mem) + "\n";
  t += requeue ? "#SBATCH --requeue\n" : "#SBATCH --no-requeue\n";
  // 120 s before the time limit the cell gets SIGUSR1: its run checkpoints and it is requeued
  if (requeue) t += "#SBATCH --signal=B:USR1@120\n";
  t += comment;
  std::string cmd;
  for (const std::string& a : argv)
    cmd += (cmd.empty() ? "" : " ") + (a == kArrayTaskId ? "\"" + a + "\"" : ShellQuote(a));
  t += "exec " + cmd + "\n";
  return t;
}

// sbatch --parsable: the job id, or afb::Error with sbatch's own error line.
std::string Sbatch(const std::vector<std::string>& args,
                   const std::vector<std::string>& submitted) {
  std::vector<std::string> argv = {"sbatch", "--parsable"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::string out, err;
  const int code = runner::RunCaptured(argv, &out, &err);
  const std::string id = LastLine(out).substr(0, LastLine(out).find(';'));
  if (code != 0 || id.empty() || id.find_first_not_of("0123456789") != std::string::npos) {
    // take back what this submission queued already, so a retry does not run cells twice
    if (!submitted.empty()) {
      std::vector<std::string> cancel = {"scancel"};
      cancel.insert(cancel.end(), submitted.begin(), submitted.end());
      std::string o2, e2;
      runner::RunCaptured(cancel, &o2, &e2);
    }
    const std::string why = LastLine(err).empty() ? LastLine(out) : LastLine(err);
    Fail("sbatch {} failed (exit {}): {}", args.back(), code, why.empty() ? "no output" : why);
  }
  return id;
}

void SubmitSlurm(const Manifest& m, const std::string& dir, const std::vector<int>& cells,
                 const std::vector<int>& pretrain, const SubmitOptions& o) {
  const std::string self = runner::SelfPath();
  const SlurmOptions& s = o.slurm;
  const std::string sdir = dir + "/slurm", logs = dir + "/logs";
  MakeDirs(sdir);
  MakeDirs(logs);
  const std::string tag = m.name, log_pattern = PatternLiteral(logs);

  // the scripts: pretraining array, cell array, report
  const std::string pre_path = sdir + "/pretrain.sbatch", cells_path = sdir + "/cells.sbatch",
                    report_path = sdir + "/report.sbatch";
  std::vector<std::pair<std::string, std::string>> scripts;
  if (!pretrain.empty())
    scripts.emplace_back(
        pre_path,
        SbatchScript("afb-pretrain-" + tag, Ranges(pretrain), log_pattern + "/pretrain-%a.out", s,
                     true,
                     "# afbench sweep: planner pretraining job <index> of sweep.json (dataset "
                     "made first if missing; the planner cache makes a rerun instant)\n",
                     {self, "sweep", "pretrain", dir, "--index", kArrayTaskId}));
  scripts.emplace_back(
      cells_path,
      SbatchScript("afb-cells-" + tag, Ranges(cells), log_pattern + "/cell-%a.out", s, true,
                   "# afbench sweep: one (task, method, seed) cell per array task, the index is "
                   "the cell's in sweep.json.\n# A complete run folder is skipped, a "
                   "checkpointed one resumed (also after a requeue).\n",
                   {self, "sweep", "cell", dir, "--index", kArrayTaskId}));
  SlurmOptions report_opts = s;
  report_opts.cpus_per_task = 1;
  scripts.emplace_back(
      report_path,
      SbatchScript("afb-report-" + tag, "", log_pattern + "/report.out", report_opts, false,
                   "# afbench sweep: the report over whatever run folders "
                   "exist (runs after the cells, finished or not)\n",
                   ReportArgv(m, dir, self)));
  for (const auto& [path, text] : scripts) WriteFileAtomic(path, text);
  const std::string dep_cells = pretrain.empty() ? "" : "--dependency=afterok:<pretrain job>";
  std::vector<std::string> commands;
  if (!pretrain.empty()) commands.push_back("sbatch --parsable " + ShellQuote(pre_path));
  commands.push_back("sbatch --parsable " +
                     (pretrain.empty() ? "" : dep_cells + " --kill-on-invalid-dep=yes ") +
                     ShellQuote(cells_path));
  commands.push_back("sbatch --parsable --dependency=afterany:<cells job> " +
                     ShellQuote(report_path));
  if (cells.back() > 1000)
    fmt::print(
        "note: cell index {} is above Slurm's default MaxArraySize (1001); the cluster "
        "must allow it\n",
        cells.back());
  if (o.dry_run) {
    fmt::print("slurm scripts (--dry-run: nothing submitted):\n");
    for (const auto& [path, text] : scripts) fmt::print("--- {}\n{}", path, text);
    fmt::print("--- submitted with\n");
    for (const std::string& c : commands) fmt::print("{}\n", c);
    return;
  }

  // submit: pretraining, then the cells after it (afterok), the report after them (afterany)
  std::vector<std::string> submitted;
  std::string pre_job, cells_job, report_job;
  if (!pretrain.empty()) {
    pre_job = Sbatch({pre_path}, submitted);
    submitted.push_back(pre_job);
  }
  std::vector<std::string> cell_args;
  if (!pre_job.empty())
    cell_args = {"--dependency=afterok:" + pre_job, "--kill-on-invalid-dep=yes"};
  cell_args.push_back(cells_path);
  cells_job = Sbatch(cell_args, submitted);
  submitted.push_back(cells_job);
  report_job = Sbatch({"--dependency=afterany:" + cells_job, report_path}, submitted);

  // the record of submissions (slurm/jobs.json)
  const std::string jobs_path = sdir + "/jobs.json";
  json jobs = fs::exists(jobs_path) ? json::parse(ReadFile(jobs_path), nullptr, false) : json();
  if (!jobs.is_array()) jobs = json::array();
  jobs.push_back({{"submitted", Now()},
                  {"pretrain_job", pre_job},
                  {"pretrain", pretrain},
                  {"cells_job", cells_job},
                  {"cells", cells},
                  {"report_job", report_job}});
  WriteFileAtomic(jobs_path, jobs.dump(2) + "\n");
  fmt::print("submitted: {}cells job {} (array {}), report job {} (afterany)\n",
             pre_job.empty()
                 ? ""
                 : fmt::format("pretraining job {} (array {}), ", pre_job, Ranges(pretrain)),
             cells_job, Ranges(cells), report_job);
  fmt::print("  follow it: afbench sweep status {}\n", dir);
  std::fflush(stdout);
  if (!o.wait) return;

  // --wait: until the report job has left the queue
  Stopwatch watch;
  int errors = 0;
  while (true) {
    std::string out, err;
    const int code =
        runner::RunCaptured({"squeue", "-h", "-j", report_job, "-o", "%A"}, &out, &err);
    if (code == 0 && LastLine(out).empty()) break;
    if (code != 0) {
      if (err.find("Invalid job id") != std::string::npos) break;  // finished and purged
      if (++errors > 30) Fail("squeue keeps failing: {}", LastLine(err));
    }
    std::this_thread::sleep_for(std::chrono::seconds(2));
  }
  fmt::print("sweep jobs finished after {}\n", FormatDuration(watch.Seconds()));
}

// "8 cells (2 tasks x 2 methods x 2 seeds)", singular where a count is 1.
std::string CellShape(const Manifest& m) {
  auto n = [](size_t k, const char* what) {
    return fmt::format("{} {}{}", k, what, k == 1 ? "" : "s");
  };
  return fmt::format("{} ({} x {} x {})", n(m.cells.size(), "cell"), n(m.tasks.size(), "task"),
                     n(m.methods.size(), "method"), n(m.seeds.size(), "seed"));
}

void PrintStatusTable(const Manifest& m, const std::string& dir,
                      std::map<std::string, int>* counts);

void Submit(Manifest m, const std::string& dir, const SubmitOptions& o) {
  // which cells: selected, not complete, not running now
  Queue queue;
  std::vector<int> selected = o.only;
  if (selected.empty())
    for (size_t i = 0; i < m.cells.size(); ++i) selected.push_back(static_cast<int>(i));
  for (int i : selected)
    if (i >= static_cast<int>(m.cells.size()))
      Fail("--cells: no cell {} (the sweep has cells 0-{})", i, m.cells.size() - 1);
  std::vector<int> to_run;
  int done = 0, running = 0;
  for (int i : selected) {
    const runner::FolderCheck check = runner::InspectRunFolder(Spec(m, dir, i));
    if (check.state == runner::FolderCheck::State::kDifferent)
      Fail("{} holds a run with {}; move it away (or pass another --out) to run this sweep",
           Spec(m, dir, i).dir, check.differs);
    const CellStatus s = StatusOf(m, dir, i, queue);
    if (s.state == "done") {
      ++done;
    } else if (s.state == "running" || s.note.rfind("queued", 0) == 0) {
      ++running;
      fmt::print("  cell {} ({}) is {} ({}); left alone\n", i, CellName(m.cells[i]), s.state,
                 s.note);
    } else {
      to_run.push_back(i);
    }
  }
  std::set<int> needed;
  for (int i : to_run)
    if (m.cells[i].pretrain >= 0) needed.insert(m.cells[i].pretrain);
  const std::vector<int> pretrain(needed.begin(), needed.end());
  fmt::print(
      "afbench sweep {}: {}, preset {}, backend {}; {} done (kept), {} running, {} to run{}\n",
      dir, CellShape(m), m.preset, o.backend, done, running, to_run.size(),
      pretrain.empty() ? "" : fmt::format(" after {} pretraining job(s)", pretrain.size()));
  for (const SweepCell& c : m.cells)
    if (online::FindMethod(c.method).planner == online::PlannerKind::kTrajectory) {
      fmt::print("  AF-Guide[TT] search: {}\n", m.tt_search.Describe());
      break;
    }
  std::fflush(stdout);
  if (to_run.empty()) {
    if (!o.dry_run && running == 0) WriteSweepReport(m, dir);
    return;
  }
  if (o.backend == "local") {
    RunLocal(m, dir, to_run, pretrain, o);
  } else {
    SubmitSlurm(m, dir, to_run, pretrain, o);
    if (o.wait) {
      std::map<std::string, int> counts;
      PrintStatusTable(m, dir, &counts);
      const int not_done = static_cast<int>(m.cells.size()) - counts["done"];
      if (not_done > 0)
        Fail("{} of {} cells are not done; `afbench sweep resubmit {}` runs them", not_done,
             m.cells.size(), dir);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// afbench sweep status DIR

void PrintStatusTable(const Manifest& m, const std::string& dir,
                      std::map<std::string, int>* counts) {
  Queue queue;
  fmt::print("sweep {}: {}, preset {}, backend {}\n", dir, CellShape(m), m.preset, m.backend);
  fmt::print("  {:>4}  {:<22} {:<14} {:>4}  {:<11} {:>15}  {:>7}  {}\n", "cell", "task", "method",
             "seed", "state", "steps", "score", "note");
  for (size_t i = 0; i < m.cells.size(); ++i) {
    const SweepCell& c = m.cells[i];
    const CellStatus s = StatusOf(m, dir, static_cast<int>(i), queue);
    ++(*counts)[s.state];
    fmt::print("  {:>4}  {:<22} {:<14} {:>4}  {:<11} {:>15}  {:>7}  {}\n", i, c.task,
               online::FindMethod(c.method).report_name, c.seed, s.state,
               fmt::format("{}/{}", s.steps, c.total_steps),
               std::isfinite(s.score) ? fmt::format("{:.1f}", s.score) : "-", s.note);
  }
  std::string line;
  for (const char* k : {"done", "running", "interrupted", "failed", "pending"})
    line += fmt::format("{}{} {}", line.empty() ? "" : ", ", (*counts)[k], k);
  fmt::print("{} cells: {}\n", m.cells.size(), line);
}

// ---------------------------------------------------------------------------------------------
// afbench sweep cell DIR --index i (one array task)

volatile std::sig_atomic_t g_signal = 0;
void OnSignal(int sig) { g_signal = sig; }

int DefaultThreads(const Manifest& m, int threads) {
  if (threads > 0) return threads;
  const std::string slurm = Env("SLURM_CPUS_PER_TASK");
  if (!slurm.empty() && slurm.find_first_not_of("0123456789") == std::string::npos)
    return std::max(1, std::stoi(slurm));
  return m.backend == "slurm" ? m.slurm.cpus_per_task : Cores();
}

void RunCell(const std::string& dir, int index, int threads_flag) {
  const Manifest m = LoadManifest(dir);
  if (index < 0 || index >= static_cast<int>(m.cells.size()))
    Fail("{}: no cell {} (cells 0-{})", dir, index, m.cells.size() - 1);
  const SweepCell& cell = m.cells[index];
  const runner::CellSpec spec = Spec(m, dir, index);
  const std::string state_path = StatePath(dir, "cell", index);
  const std::string name = CellName(cell);
  // one process per cell at a time
  if (!TryLock(fmt::format("{}/state/cell-{}.lock", dir, index), /*wait=*/false))
    Fail("cell {} ({}) is being run by another process (see {})", index, name, state_path);

  const runner::FolderCheck check = runner::InspectRunFolder(spec);
  if (check.state == runner::FolderCheck::State::kFinished) {
    json st = StateBase("done");
    st["steps"] = check.checkpoint;
    WriteFileAtomic(state_path, st.dump(2) + "\n");
    fmt::print("cell {} ({}): already complete ({} env steps), skipped\n", index, name,
               check.checkpoint);
    return;
  }
  if (check.state == runner::FolderCheck::State::kDifferent) {
    json st = StateBase("failed");
    st["exit_code"] = 1;
    st["error"] = "its folder holds another run: " + check.differs;
    st["log"] = spec.dir;
    WriteFileAtomic(state_path, st.dump(2) + "\n");
    Fail("cell {} ({}): {} holds a run with {}; move it away to run this cell", index, name,
         spec.dir, check.differs);
  }

  const int threads = DefaultThreads(m, threads_flag);
  json st = StateBase("running");
  st["started"] = Now();
  st["resumed_from"] = check.checkpoint;
  st["threads"] = threads;
  WriteFileAtomic(state_path, st.dump(2) + "\n");
  fmt::print("cell {} ({}): {} in {} with {} thread(s)\n", index, name,
             check.checkpoint > 0 ? fmt::format("resuming at step {}", check.checkpoint)
                                  : std::string("starting"),
             spec.dir, threads);
  std::fflush(stdout);

  // the train child; SIGTERM / SIGINT (scancel, a local stop) go on to it as SIGTERM, and so does
  // SIGUSR1 (Slurm's --signal ahead of the time limit), after which the job is requeued
  struct sigaction on {};
  on.sa_handler = OnSignal;
  sigemptyset(&on.sa_mask);
  ::sigaction(SIGTERM, &on, nullptr);
  ::sigaction(SIGINT, &on, nullptr);
  ::sigaction(SIGUSR1, &on, nullptr);
  Stopwatch watch;
  const pid_t pid = runner::StartTrain(spec, threads, SourceCommit(), runner::SelfPath(),
                                       /*own_group=*/false);
  int status = 0;
  bool forwarded = false;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) break;
    if (g_signal && !forwarded) {
      ::kill(pid, SIGTERM);
      forwarded = true;
    }
  }
  const int code = runner::ExitCode(status);
  const std::string log = spec.dir + "/train.log";
  const int64_t at = runner::LatestCheckpoint(spec.dir);
  if (code == 0) {
    json done = StateBase("done");
    done["started"] = st["started"];
    done["steps"] = at;
    done["wall_s"] = watch.Seconds();
    WriteFileAtomic(state_path, done.dump(2) + "\n");
    fmt::print("cell {} ({}): done, {} env steps in {}\n", index, name, at,
               FormatDuration(watch.Seconds()));
    return;
  }
  if (g_signal || code == kExitInterrupted) {
    // the child checkpointed its current step (exit 3) or was stopped by a signal
    const int sig = g_signal ? int(g_signal) : SIGTERM;
    json stop = StateBase("interrupted");
    stop["why"] = fmt::format("stopped by signal {} at checkpoint {}", sig, at);
    const char* job = std::getenv("SLURM_JOB_ID");
    if (g_signal == SIGUSR1 && job != nullptr) {
      // the time limit is near: back into the queue; the requeued task resumes the checkpoint
      std::string error;
      const int rc = runner::RunForwarding({"scontrol", "requeue", job}, /*capture_stderr=*/true,
                                           &error, nullptr);
      stop["requeued"] = rc == 0;
      if (rc != 0) stop["requeue_error"] = error;
    }
    stop["log"] = log;
    WriteFileAtomic(state_path, stop.dump(2) + "\n");
    fmt::print("cell {} ({}): stopped by signal {}; its checkpoint is at step {}\n", index, name,
               sig, at);
    std::fflush(stdout);
    std::exit(kExitInterrupted);
  }
  json failed = StateBase("failed");
  failed["exit_code"] = code;
  failed["error"] = runner::LastLogLine(log);
  failed["log"] = log;
  failed["checkpoint"] = at;
  WriteFileAtomic(state_path, failed.dump(2) + "\n");
  Fail("cell {} ({}) failed (exit {}): {} (log: {})", index, name, code, runner::LastLogLine(log),
       log);
}

// afbench sweep pretrain DIR --index j
void RunPretrainJob(const std::string& dir, int index, int threads_flag) {
  const Manifest m = LoadManifest(dir);
  if (index < 0 || index >= static_cast<int>(m.pretrain.size()))
    Fail("{}: no pretraining job {} ({} of them)", dir, index, m.pretrain.size());
  const PretrainJob& job = m.pretrain[index];
  const TaskSpec& task = FindTask(job.task);
  const std::string self = runner::SelfPath();
  const std::string state_path = StatePath(dir, "pretrain", index);
  json st = StateBase("running");
  WriteFileAtomic(state_path, st.dump(2) + "\n");
  try {
    {
      // one job per task makes a missing dataset; the others wait for it
      TryLock(fmt::format("{}/state/dataset-{}.lock", dir, task.name), /*wait=*/true);
      runner::EnsureDataset(task, self);
    }
    runner::PretrainPlanner(task, job.planner, FindPreset(m.preset),
                            DefaultThreads(m, threads_flag), "never", dir + "/" + task.name, self);
  } catch (const Error& e) {
    json failed = StateBase("failed");
    failed["error"] = e.what();
    WriteFileAtomic(state_path, failed.dump(2) + "\n");
    throw;
  }
  WriteFileAtomic(state_path, StateBase("done").dump(2) + "\n");
}

// ---------------------------------------------------------------------------------------------
// afbench sweep --tasks ... : the manifest, checked against an existing one, then Submit

struct SweepArgs {
  std::string tasks, methods, seeds, preset = "quick", backend = "local", out, name, cells;
  std::string progress = "auto";
  int64_t steps = 0;
  int jobs = 0, threads = 0;
  bool dry_run = false, wait = false, seeds_given = false;
  SlurmOptions slurm;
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
        Env("PATH"));
}

// The first difference between the cells a folder's manifest holds and the ones asked for.
std::string CellsDiffer(const Manifest& have, const Manifest& want) {
  if (have.preset != want.preset)
    return fmt::format("preset {} there, {} asked for", have.preset, want.preset);
  const bool tt = std::any_of(want.cells.begin(), want.cells.end(), [](const SweepCell& c) {
    return online::FindMethod(c.method).planner == online::PlannerKind::kTrajectory;
  });
  if (tt && have.tt_search != want.tt_search)
    return fmt::format("AF-Guide[TT] search {} there, {} asked for", have.tt_search.Describe(),
                       want.tt_search.Describe());
  auto settings = [](const Manifest& m) {
    std::string t;
    for (const auto& [k, v] : m.set) t += fmt::format("{}{}={}", t.empty() ? "" : " ", k, v);
    return t.empty() ? std::string("none") : t;
  };
  if (settings(have) != settings(want))
    return fmt::format("train settings {} there, {} asked for", settings(have), settings(want));
  auto describe = [](const SweepCell& c) {
    return fmt::format("{} ({} steps)", c.dir, c.total_steps);
  };
  for (size_t i = 0; i < std::max(have.cells.size(), want.cells.size()); ++i) {
    const std::string a = i < have.cells.size() ? describe(have.cells[i]) : "none";
    const std::string b = i < want.cells.size() ? describe(want.cells[i]) : "none";
    if (a != b)
      return fmt::format("{} cells there, {} asked for; cell {} is {} there, {} here",
                         have.cells.size(), want.cells.size(), i, a, b);
  }
  return "";
}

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
  CheckBackend(a.backend, a.dry_run);
  // the resources are only ever written into #SBATCH lines (sweep.json keeps them for a later
  // `resubmit --backend slurm`)
  CheckSbatchText("--partition", a.slurm.partition);
  CheckSbatchText("--time", a.slurm.time);
  CheckSbatchText("--mem", a.slurm.mem);
  if (a.backend == "slurm") CheckSbatchText("--name", a.name);
  std::vector<int> only;
  if (!a.cells.empty()) only = runner::ParseNumberList(a.cells, "--cells", "cell");

  // --- the manifest ---
  Manifest m;
  char stamp[32];
  const std::time_t t = std::time(nullptr);
  std::strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", std::localtime(&t));
  m.name = a.name.empty() ? stamp : a.name;
  const std::string dir =
      fs::absolute(a.out.empty() ? "runs/sweep-" + m.name : a.out).lexically_normal().string();
  if (a.name.empty() && !a.out.empty()) m.name = fs::path(dir).filename().string();
  // the folder is in --output and the scripts' command lines; refused before anything is written
  if (a.backend == "slurm")
    CheckSbatchText(
        a.out.empty() ? "the sweep folder (runs/sweep-<name> in the current folder)" : "--out",
        dir);
  m.commit = SourceCommit();
  m.created = Now();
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
        SweepCell c;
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

  if (fs::exists(ManifestPath(dir))) {
    const Manifest have = LoadManifest(dir);  // another version: refused
    if (a.backend == "slurm") CheckSbatchText("name in " + ManifestPath(dir), have.name);
    const std::string differs = CellsDiffer(have, m);
    if (!differs.empty())
      Fail(
          "{} holds a sweep of other cells ({}); `afbench sweep resubmit {}` continues that "
          "one, or pass another --out",
          dir, differs, dir);
    // the same cells: keep its history, take this command's backend and resources
    Manifest keep = have;
    keep.backend = m.backend;
    keep.slurm = m.slurm;
    m = keep;
  }
  if (!a.dry_run || !fs::exists(ManifestPath(dir))) WriteFileAtomic(ManifestPath(dir), m.ToJson());

  SubmitOptions o;
  o.backend = a.backend;
  o.slurm = a.slurm;
  o.jobs = a.jobs;
  o.threads = a.threads;
  o.dry_run = a.dry_run;
  o.wait = a.wait;
  o.only = only;
  o.progress = a.progress;
  Submit(m, dir, o);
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
    const Manifest m = LoadManifest(*status_dir);
    std::map<std::string, int> counts;
    PrintStatusTable(m, fs::absolute(*status_dir).lexically_normal().string(), &counts);
  });

  CLI::App* resubmit = cmd->add_subcommand(
      "resubmit", "Run the cells of a sweep folder that are not complete (its manifest's backend)");
  auto r = std::make_shared<SubmitOptions>();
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
    const Manifest m = LoadManifest(dir);
    SubmitOptions o = *r;
    if (o.backend.empty()) o.backend = m.backend;
    CheckBackend(o.backend, o.dry_run);
    if (o.backend == "slurm") {
      CheckSbatchText("the sweep folder path", dir);
      CheckManifestSbatchText(m, dir);
    }
    runner::ParseProgressMode(o.progress);
    if (o.jobs < 0) Fail("--jobs must be 1 or more (got {})", o.jobs);
    if (o.threads < 0) Fail("--threads must be 1 or more (got {})", o.threads);
    o.slurm = m.slurm;
    if (!r_cells->empty()) o.only = runner::ParseNumberList(*r_cells, "--cells", "cell");
    Submit(m, dir, o);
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
    RunCell(fs::absolute(*u_dir).lexically_normal().string(), *u_index, *u_threads);
  });
  CLI::App* pre = cmd->add_subcommand("pretrain", "Run one pretraining job of a sweep")->group("");
  pre->add_option("DIR", *u_dir)->required();
  pre->add_option("--index", *u_index)->required();
  pre->add_option("--threads", *u_threads);
  pre->callback([u_dir, u_index, u_threads] {
    RunPretrainJob(fs::absolute(*u_dir).lexically_normal().string(), *u_index, *u_threads);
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
