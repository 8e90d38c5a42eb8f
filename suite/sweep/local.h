// The local backend: a sweep's pretraining jobs one after another, then its cells as
// `afbench sweep cell` children on this machine's cores, with a progress display.
#pragma once

#include <string>
#include <vector>

#include "suite/sweep/manifest.h"
#include "suite/sweep/submit.h"

namespace afb::sweep {

// Runs pretraining jobs `pretrain`, then cells `cells` (o.jobs at a time, o.threads each), then
// the report; --dry-run writes and prints the plan instead (DIR/local-plan.txt). A stop (SIGINT,
// SIGTERM) leaves the running cells at their last checkpoint and exits 130; a failed cell or
// pretraining job is an error naming it.
void RunLocal(const Manifest& m, const std::string& dir, const std::vector<int>& cells,
              const std::vector<int>& pretrain, const SubmitOptions& o);

}  // namespace afb::sweep
