#include "suite/sweep/cell.h"

#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/file_lock.h"
#include "core/progress.h"
#include "core/provenance.h"
#include "core/stop_signals.h"
#include "core/timer.h"
#include "datasets/tasks.h"
#include "reports/metric_sink.h"
#include "suite/presets.h"
#include "suite/runner.h"
#include "suite/sweep/manifest.h"
#include "suite/sweep/state.h"
#include "suite/sweep/util.h"

namespace afb::sweep {
namespace {

// --threads, else SLURM_CPUS_PER_TASK, else the manifest's --cpus-per-task (slurm) or the cores.
int DefaultThreads(const Manifest& m, int threads) {
  if (threads > 0) return threads;
  const std::string slurm = Env("SLURM_CPUS_PER_TASK");
  if (!slurm.empty() && slurm.find_first_not_of("0123456789") == std::string::npos)
    return std::max(1, std::stoi(slurm));
  return m.backend == "slurm" ? m.slurm.cpus_per_task : Cores();
}

// The lock of pretraining job `index`, once no other process holds it. A stop (SIGTERM, SIGINT,
// SIGUSR1) while waiting ends the wait as Interrupted, the job's state untouched.
FileLock WaitForPretrainJob(const std::string& dir, int index, const PretrainJob& job) {
  const std::string path = fmt::format("{}/state/pretrain-{}.lock", dir, index);
  FileLock lock(path, FileLock::Mode::kTry);
  if (lock.held()) return lock;
  fmt::print("pretraining job {} ({} {}) is run by another process (pid {}); waiting for it\n",
             index, job.task, job.planner, lock.holder());
  std::fflush(stdout);
  const StopSignals stops;
  for (;;) {
    if (StopSignals::Requested())
      throw Interrupted(fmt::format(
          "stopped by signal {} while waiting for another process's pretraining job {}; its "
          "state is that process's",
          StopSignals::Signal(), index));
    lock = FileLock(path, FileLock::Mode::kTry);
    if (lock.held()) return lock;
    ::usleep(200 * 1000);
  }
}

}  // namespace

void RunCell(const std::string& dir, int index, int threads_flag) {
  const Manifest m = LoadManifest(dir);
  if (index < 0 || index >= static_cast<int>(m.cells.size()))
    Fail("{}: no cell {} (cells 0-{})", dir, index, m.cells.size() - 1);
  const SweepCell& cell = m.cells[index];
  const runner::CellSpec spec = Spec(m, dir, index);
  const std::string state_path = StatePath(dir, "cell", index);
  const std::string name = CellName(cell);
  // one process per cell at a time
  const FileLock cell_lock(fmt::format("{}/state/cell-{}.lock", dir, index), FileLock::Mode::kTry);
  if (!cell_lock.held())
    Fail("cell {} ({}) is being run by another process (pid {}; see {})", index, name,
         cell_lock.holder(), state_path);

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
  const StopSignals stop_signals;
  Stopwatch watch;
  const pid_t pid = runner::StartTrain(spec, threads, SourceCommit(), runner::SelfPath(),
                                       /*own_group=*/false);
  const int code = runner::WaitChildPassingStops(pid);
  const std::string log = spec.dir + "/train.log";
  const int64_t at = reports::LatestCheckpointStep(spec.dir);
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
  const int stop_sig = StopSignals::Signal();
  if (stop_sig != 0 || code == kExitInterrupted) {
    // the child checkpointed its current step (exit 3) or was stopped by a signal
    const int sig = stop_sig != 0 ? stop_sig : SIGTERM;
    json stop = StateBase("interrupted");
    stop["why"] = fmt::format("stopped by signal {} at checkpoint {}", sig, at);
    const char* job = std::getenv("SLURM_JOB_ID");
    if (stop_sig == SIGUSR1 && job != nullptr) {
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

void RunPretrainJob(const std::string& dir, int index, int threads_flag) {
  const Manifest m = LoadManifest(dir);
  if (index < 0 || index >= static_cast<int>(m.pretrain.size()))
    Fail("{}: no pretraining job {} ({} of them)", dir, index, m.pretrain.size());
  const PretrainJob& job = m.pretrain[index];
  const TaskSpec& task = FindTask(job.task);
  const std::string self = runner::SelfPath();
  const std::string state_path = StatePath(dir, "pretrain", index);
  // one process per pretraining job at a time, and only it writes the job's state: a second one
  // waits, writing nothing, then finds the planner made (or resumes the training state a stopped
  // first one kept)
  const FileLock job_lock = WaitForPretrainJob(dir, index, job);
  json st = StateBase("running");
  WriteFileAtomic(state_path, st.dump(2) + "\n");
  try {
    {
      // one job per task makes a missing dataset; the others wait for it
      const FileLock dataset_lock(fmt::format("{}/state/dataset-{}.lock", dir, task.name),
                                  FileLock::Mode::kWait);
      runner::EnsureDataset(task, self);
    }
    // the planner file in the running state, so that `sweep status` reads how far the training
    // is without reading the dataset
    st["planner_file"] = runner::PretrainPlannerFile(task, job.planner, FindPreset(m.preset));
    WriteFileAtomic(state_path, st.dump(2) + "\n");
    runner::PretrainPlanner(task, job.planner, FindPreset(m.preset),
                            DefaultThreads(m, threads_flag), "never", dir + "/" + task.name, self);
  } catch (const Interrupted& e) {
    // stopped with its training state kept: running the job again resumes it (and a second
    // process of this job, waiting for the planner, now resumes it: its "running" stays)
    json stop = StateBase("interrupted");
    stop["why"] = e.what();
    if (st.contains("planner_file")) stop["planner_file"] = st["planner_file"];
    WriteFileAtomic(state_path, stop.dump(2) + "\n");
    throw;
  } catch (const Error& e) {
    json failed = StateBase("failed");
    failed["error"] = e.what();
    WriteFileAtomic(state_path, failed.dump(2) + "\n");
    throw;
  }
  WriteFileAtomic(state_path, StateBase("done").dump(2) + "\n");
}

}  // namespace afb::sweep
