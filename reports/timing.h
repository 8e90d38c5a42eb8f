// timing.md: per task and method, wall time per run, env steps/s, update ms, planner µs per env
// step and the planner's pretraining; then every run's wall time.
#pragma once

#include <string>

#include "reports/report.h"

namespace afb::reports {

std::string TimingMarkdown(const ReportData& data, const ReportOptions& options);

}  // namespace afb::reports
