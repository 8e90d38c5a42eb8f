#include "suite/sweep/state.h"

#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <vector>

#include "algos/online/methods.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "datasets/tasks.h"
#include "reports/metric_sink.h"
#include "suite/presets.h"
#include "suite/runner.h"

namespace afb::sweep {
namespace {

namespace fs = std::filesystem;

// Whether a `sweep <kind>` process (cell or pretrain) with that pid runs on this machine.
bool UnitProcessAlive(int64_t pid, const std::string& kind) {
  if (pid <= 0 || ::kill(static_cast<pid_t>(pid), 0) != 0) return false;
  std::string cmdline;
  try {
    cmdline = ReadFile(fmt::format("/proc/{}/cmdline", pid));
  } catch (const Error&) {
    return false;
  }
  return cmdline.find("sweep" + std::string(1, '\0') + kind) != std::string::npos;
}

// Unit i's status (kind "cell" or "pretrain") from its state file's JSON `st` (running ones
// checked against the queue or the process table), then, if it is not running or done, from the
// Slurm submissions in <dir>/slurm/jobs.json that still hold it.
CellStatus StatusFromState(const json& st, const std::string& dir, const std::string& kind, int i,
                           Queue& queue) {
  CellStatus s;
  const std::string state = st.is_object() ? st.value("state", std::string()) : "";
  const std::string job = st.is_object() ? st.value("job_id", std::string()) : "";
  const std::string host = st.is_object() ? st.value("host", std::string()) : "";
  if (state == "running") {
    bool alive;
    if (!job.empty() && queue.Known()) {
      alive = queue.Has(job);
    } else if (host == ShortHostname()) {
      alive = UnitProcessAlive(st.value("pid", int64_t{0}), kind);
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
    s.note = st.contains("exit_code")
                 ? fmt::format("exit {}: {}; log {}", st.value("exit_code", -1),
                               st.value("error", std::string()), st.value("log", std::string()))
                 : st.value("error", std::string());
  } else if (state == "done") {
    s.state = "done";
  } else {
    s.state = "pending";
  }
  // not running, but submitted and still in the queue (waiting, or requeued)
  if (s.state != "running" && s.state != "done") {
    const std::string jobs_path = dir + "/slurm/jobs.json";
    const json jobs =
        fs::exists(jobs_path) ? json::parse(ReadFile(jobs_path), nullptr, false) : json();
    const std::string units = kind == "cell" ? "cells" : "pretrain";
    if (jobs.is_array())
      for (const json& sub : jobs) {
        const std::vector<int> listed = sub.value(units, std::vector<int>());
        const std::string array =
            sub.value(units == "cells" ? "cells_job" : "pretrain_job", std::string());
        if (std::find(listed.begin(), listed.end(), i) != listed.end() && !array.empty() &&
            queue.HasTask(array, i)) {
          s.state = "pending";
          s.note = fmt::format("queued as job {}_{}", array, i);
        }
      }
  }
  return s;
}

// "1 done, 0 running, 0 interrupted, 0 failed, 2 pending"
std::string CountLine(std::map<std::string, int>& counts) {
  std::string line;
  for (const char* k : {"done", "running", "interrupted", "failed", "pending"})
    line += fmt::format("{}{} {}", line.empty() ? "" : ", ", counts[k], k);
  return line;
}

}  // namespace

std::string StatePath(const std::string& dir, const std::string& kind, int i) {
  return fmt::format("{}/state/{}-{}.json", dir, kind, i);
}

json ReadState(const std::string& path) {
  if (!fs::exists(path)) return json();
  const json j = json::parse(ReadFile(path), nullptr, false);
  return j.is_discarded() ? json() : j;
}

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

bool Queue::Known() {
  Load();
  return known_;
}

bool Queue::Has(const std::string& job) {
  Load();
  return jobs_.count(job) > 0;
}

bool Queue::HasTask(const std::string& job, int task) {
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

void Queue::Load() {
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

CellStatus StatusOf(const Manifest& m, const std::string& dir, int i, Queue& queue) {
  CellStatus s;
  const runner::CellSpec spec = Spec(m, dir, i);
  runner::Cell progress;
  progress.spec = spec;
  runner::ReadCellProgress(progress);
  s.steps = std::max(progress.steps, reports::LatestCheckpointStep(spec.dir));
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
  const CellStatus from_state =
      StatusFromState(ReadState(StatePath(dir, "cell", i)), dir, "cell", i, queue);
  s.state = from_state.state == "done" ? "pending" : from_state.state;  // the folder says done
  s.note = from_state.note;
  if (s.state == "pending" && s.note.empty() && check.state == runner::FolderCheck::State::kPartial)
    s.note = fmt::format("checkpoint at step {}", check.checkpoint);
  return s;
}

CellStatus PretrainStatusOf(const Manifest& m, const std::string& dir, int j, Queue& queue) {
  const json st = ReadState(StatePath(dir, "pretrain", j));
  CellStatus s = StatusFromState(st, dir, "pretrain", j, queue);
  if (s.state == "done" && st.contains("updated")) s.note = "at " + st.value("updated", "");
  if (s.state == "running" || s.state == "interrupted") {  // how far, from its training state
    const PretrainJob& job = m.pretrain[static_cast<size_t>(j)];
    const Preset& preset = FindPreset(m.preset);
    const std::string at =
        st.contains("planner_file") && st["planner_file"].is_string()
            ? runner::PretrainProgressNote(st["planner_file"].get<std::string>(), preset)
            : runner::PretrainProgressNote(FindTask(job.task), job.planner, preset);
    if (!at.empty()) s.note = at + "; " + s.note;
  }
  return s;
}

void PrintStatusTable(const Manifest& m, const std::string& dir,
                      std::map<std::string, int>* counts) {
  Queue queue;
  fmt::print("sweep {}: {}, preset {}, backend {}\n", dir, CellShape(m), m.preset, m.backend);
  if (!m.pretrain.empty()) {
    std::map<std::string, int> jobs;
    fmt::print("  {:>4}  {:<22} {:<14} {:<11}  {}\n", "job", "pretraining", "planner", "state",
               "note");
    for (size_t j = 0; j < m.pretrain.size(); ++j) {
      const PretrainJob& p = m.pretrain[j];
      CellStatus s = PretrainStatusOf(m, dir, static_cast<int>(j), queue);
      ++jobs[s.state];
      fmt::print("  {:>4}  {:<22} {:<14} {:<11}  {}\n", j, p.task, p.planner, s.state, s.note);
    }
    fmt::print("{} pretraining job(s): {}\n", m.pretrain.size(), CountLine(jobs));
  }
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
  fmt::print("{} cells: {}\n", m.cells.size(), CountLine(*counts));
}

}  // namespace afb::sweep
