// claims.md: the paper's claims (AF-Guide against SAC, the choice of dataset, the ablations,
// antmaze success), each tested at the paper's budget with our figure beside the paper's.
#pragma once

#include <string>

#include "reports/report.h"

namespace afb::reports {

// Each claim tested per task on the runs present: each side's return and normalized score at the
// paper's budget (500k env steps; 1M for walker2d and antmaze), the difference with its Welch t
// interval, the verdict (supported, contradicted, not resolved at n + m seeds) and the paper's
// own figure; claims without runs say they were not tested.
std::string ClaimsMarkdown(const ReportData& data, const ReportOptions& options);

}  // namespace afb::reports
