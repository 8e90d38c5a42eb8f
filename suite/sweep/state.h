// What each cell and pretraining job of a sweep is doing: the state files (state/<kind>-<i>.json,
// written atomically by whoever runs the unit), the locks that keep one process per unit, the
// Slurm queue as squeue shows it, and the status of a cell put together from all of them.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <set>
#include <string>

#include "suite/sweep/manifest.h"
#include "suite/sweep/util.h"

namespace afb::sweep {

// DIR/state/<kind>-<i>.json; kind: cell | pretrain.
std::string StatePath(const std::string& dir, const std::string& kind, int i);

// A state file's JSON; null when it is missing or unreadable.
json ReadState(const std::string& path);

// The fields every state has: the state, who runs it and where (host, pid, Slurm job id), when.
json StateBase(const std::string& state);

// Slurm jobs in the queue (pending, running, completing) by squeue's %i: "12" or "12_7" for
// array task 7 (pending tasks of an array show as one "12_[3-7]" entry). squeue is asked once,
// and only when a cell has a job id to look up.
class Queue {
 public:
  // Whether squeue answered; then `Has` tells.
  bool Known();
  bool Has(const std::string& job);
  // Whether array task `task` of array job `job` waits or runs ("12_7", or in "12_[3-7,9%2]").
  bool HasTask(const std::string& job, int task);

 private:
  void Load();
  bool loaded_ = false, known_ = false;
  std::set<std::string> jobs_;
};

struct CellStatus {
  std::string state;  // done | running | interrupted | failed | pending
  int64_t steps = 0;
  double score = NAN;
  std::string note;
};

// Cell i's status, from its run folder, its state file and (submitted to Slurm) the queue.
CellStatus StatusOf(const Manifest& m, const std::string& dir, int i, Queue& queue);

// Pretraining job j's status from its state file (and the queue): done | running | interrupted |
// failed | pending; a running or interrupted one's note starts with the update its training
// state was saved at.
CellStatus PretrainStatusOf(const Manifest& m, const std::string& dir, int j, Queue& queue);

// `afbench sweep status`: one line per pretraining job and their count, then one line per cell
// and the count of each state (also in `counts`, cells only).
void PrintStatusTable(const Manifest& m, const std::string& dir,
                      std::map<std::string, int>* counts);

}  // namespace afb::sweep
