// summary.md: per task, each method's final score, best so far and AUC (mean ± std and IQM with
// its interval), the paper's ablation views and links to the plots; across tasks, the final
// normalized score's IQM, mean and median and the performance profile (reports/across_tasks.h);
// and every run folder read.
#pragma once

#include <string>

#include "reports/report.h"

namespace afb::reports {

std::string SummaryMarkdown(const ReportData& data, const ReportOptions& options);

}  // namespace afb::reports
