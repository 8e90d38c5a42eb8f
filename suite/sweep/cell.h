// The units of work both backends run, each as a hidden subcommand of its own process:
// `afbench sweep cell DIR --index i` (one cell) and `afbench sweep pretrain DIR --index j` (one
// pretraining job). Each reads the manifest and records what it does in DIR/state/.
#pragma once

#include <string>

namespace afb::sweep {

// Runs cell `index` through the runner like `afbench run` does: a complete run folder is
// skipped, a checkpointed one resumed, anything else started. One process per cell at a time.
// SIGTERM, SIGINT and SIGUSR1 stop the run at a checkpoint (exit kExitInterrupted); SIGUSR1 in
// a Slurm job also requeues it. Threads: `threads_flag` (--threads) when above 0, else
// SLURM_CPUS_PER_TASK, else the manifest's --cpus-per-task (slurm backend) or the cores (local).
void RunCell(const std::string& dir, int index, int threads_flag);

// Pretraining job `index`: the task's dataset made first if it is missing (one job per task
// makes it, the others wait), then the planner pretrained (cached). Threads as for
// RunCell.
void RunPretrainJob(const std::string& dir, int index, int threads_flag);

}  // namespace afb::sweep
