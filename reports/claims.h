// claims.md: the paper's claims (learning speed against SAC, the ablations, antmaze success).
#pragma once

#include <string>

#include "reports/report.h"

namespace afb::reports {

// Each claim checked per task on the runs present with a Welch t interval of the difference;
// untested claims say so.
std::string ClaimsMarkdown(const ReportData& data, const ReportOptions& options);

}  // namespace afb::reports
