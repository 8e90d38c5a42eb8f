// SIGTERM, SIGINT and SIGUSR1 (a batch system's warning ahead of its time limit) as a request to
// stop: while a StopSignals object lives, any of them sets a flag that long loops (the online
// loop, planner pretraining) read between steps; they then save their state at the current step
// and stop, and the same command resumes them. Parents that wait for such a child read the same
// flag and pass the stop on (runner::RunForwarding, runner::RunCellPool, sweep::RunCell); the
// signals stay blocked in the threads a StopSignals object makes, and runner::Spawn unblocks them
// in its children. The previous handlers and mask come back when the last object goes.
#pragma once

namespace afb {

class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  static bool Requested();
  static int Signal();     // the signal that asked (0: none)
  static void Clear();     // tests
  static void Raise(int);  // as if the signal had arrived (tests)
};

}  // namespace afb
