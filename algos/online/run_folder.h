// The run folder's bookkeeping, apart from the loop that fills it: the writer's lock, what
// --overwrite may remove, the checkpoint generations, the failure mark, and the stop signals.
//
// A run folder (runs/<task>/<method>/seed-<k>/) holds only what afbench writes there:
//   config.json  progress.csv  events.log  trajectories.csv  checkpoint/  failed.json  .lock
// --overwrite removes exactly these entries, and only from a folder whose config.json is one
// afbench wrote; a folder holding anything else is left alone.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/file_lock.h"

namespace afb::online {

// An exclusive lock on a run folder for the life of the object (flock on <dir>/.lock, released
// by the kernel when the process ends, however it ends). A second writer gets afb::Error at
// once, naming the holder's pid.
class RunLock {
 public:
  explicit RunLock(const std::string& dir);

 private:
  FileLock lock_;
};

// Appends one line to <dir>/events.log (best effort; never fails a run).
void LogEvent(const std::string& dir, const std::string& line);
// ` machine="<CPU model> (<n> cores)"`: the machine a session of a run ran on, which the start,
// resume and extend events end with (reports read it back: reports/run_folders.h).
std::string MachineField();

// True when `dir` holds a config.json that afbench wrote (it names an afbench_version).
bool IsRunFolder(const std::string& dir);

// --overwrite: removes afbench's own entries of a run folder. A folder that exists, is not empty
// and is not a run folder is refused (afb::Error); its contents are not touched.
void ClearRunFolder(const std::string& dir);

// Checkpoint generations in <dir>/checkpoint: agent-<step>.bin + loop-<step>.bin, LATEST naming
// the newest. The two newest complete generations are kept.
std::vector<int64_t> CheckpointSteps(const std::string& ckpt_dir);   // complete ones, ascending
void PruneCheckpoints(const std::string& ckpt_dir, int64_t newest);  // keep newest + previous

// The failure mark (failed.json): a run that diverged. `report` shows such a run as diverged
// instead of scoring it; train refuses to resume it.
struct RunFailure {
  std::string reason;    // "diverged"
  int64_t step = 0;      // env step at which it was seen
  std::string quantity;  // "critic loss", "actor parameters", ...
  double value = 0;
};
void MarkFailed(const std::string& dir, const RunFailure& failure);
std::optional<RunFailure> ReadFailure(const std::string& dir);

// A run that diverged at env step `step` (`quantity` is `value`) stops at once: the folder is
// marked failed, events.log says so, and the afb::Error names the last good checkpoint, which
// stays.
[[noreturn]] void FailDiverged(const std::string& dir, int64_t step, const char* quantity,
                               double value);

// A run stopped by a stop signal at env step `step`, its checkpoint written: events.log says so
// and afb::Interrupted tells the caller that the same command resumes it.
[[noreturn]] void ThrowInterrupted(const std::string& dir, int64_t step);

}  // namespace afb::online
