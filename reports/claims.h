// claims.md: the paper's claims (AF-Guide against SAC, the choice of dataset, the ablations,
// antmaze success), each tested at the paper's budget with our figure beside the paper's.
#pragma once

#include <string>
#include <vector>

#include "reports/report.h"

namespace afb::reports {

// Each claim tested per task on the runs present: each side's return and normalized score at the
// paper's budget (500k env steps; 1M for walker2d and antmaze), the difference with its Welch t
// interval, the verdict (supported, contradicted, not resolved at n + m seeds) and the paper's
// own figure; claims without runs say they were not tested.
// With options.reasons_file set, each claim's table is followed by the reasons that match its
// rows, and a contradicted row without one says so; a reason that matches no row fails.
std::string ClaimsMarkdown(const ReportData& data, const ReportOptions& options);

// The reasons of a JSON file: an array of {"claim": N, "task": "...", "test": "..." (optional),
// "kind": "measured" | "guess", "reason": "..."}. Bad input fails with one line naming the
// file and the entry.
std::vector<ClaimReason> ReadClaimReasons(const std::string& path);

}  // namespace afb::reports
