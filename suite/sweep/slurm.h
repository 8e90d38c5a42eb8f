// The Slurm backend: the checks on the text that reaches #SBATCH lines, and the submission of a
// sweep as sbatch job arrays (pretraining, then the cells, then the report) recorded in
// DIR/slurm/jobs.json.
#pragma once

#include <string>
#include <vector>

#include "suite/sweep/manifest.h"
#include "suite/sweep/submit.h"

namespace afb::sweep {

// Refuses what no #SBATCH value can hold, in one line: a control character (a newline ends the
// line), a double quote (it would end the quoted value), a backslash (sbatch's escape). `what`
// names where the value came from: a flag, or a field of a sweep.json.
void CheckSbatchText(const std::string& what, const std::string& value);

// The strings of a sweep.json that reach #SBATCH lines (it can be edited by hand).
void CheckManifestSbatchText(const Manifest& m, const std::string& dir);

// Writes DIR/slurm/{pretrain,cells,report}.sbatch for pretraining jobs `pretrain` and cells
// `cells` and submits them, each after the one before (--dry-run: prints them instead). A failed
// sbatch cancels what this call queued already. o.wait: returns once the report job has left
// the queue.
void SubmitSlurm(const Manifest& m, const std::string& dir, const std::vector<int>& cells,
                 const std::vector<int>& pretrain, const SubmitOptions& o);

}  // namespace afb::sweep
