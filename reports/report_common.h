// What the report's Markdown files share: each file's header, the protocol line under every
// table, and the report's order of tasks, methods and runs.
#pragma once

#include <string>
#include <vector>

#include "reports/aggregate.h"
#include "reports/report.h"

namespace afb::reports {

// "# <title>: <what>", when, from which command and on which machine the file was generated,
// and the machines `runs` ran on.
std::string Header(const ReportOptions& options, const std::string& what,
                   const std::vector<const RunInfo*>& runs);
// The protocol line stated under every table: preset, steps, seeds, eval, machine, commit.
std::string Protocol(const std::vector<const RunInfo*>& runs);
// The machines the runs' sessions ran on (events.log), "A/B", with the count of runs that do
// not record one: "AMD EPYC (2 cores); 3 runs unrecorded", or "unrecorded" when none does.
std::string RunMachines(const std::vector<const RunInfo*>& runs);
// Every run of the data, in its order, a SAC run shown beside other datasets once.
std::vector<const RunInfo*> AllRuns(const ReportData& data);
// "preset quick · seeds 0-2 · 100k env steps": the curve plots' subtitle.
std::string ShortProtocol(const std::vector<const RunInfo*>& runs);
// A step count as the tables write it: "1M", "1.25M", "150k", "900".
std::string Steps(double n);
// "0-3" for consecutive seeds, else "0, 2, 5".
std::string SeedList(std::vector<int> seeds);

// Tasks in name order; methods of a task in paper order.
std::vector<std::string> Tasks(const ReportData& data);
std::vector<std::string> Methods(const ReportData& data, const std::string& task);
// The runs of `task` (of `method` alone unless it is empty), in the data's order.
std::vector<const RunInfo*> RunsOf(const ReportData& data, const std::string& task,
                                   const std::string& method = "");
std::vector<MetricRow> RowsOf(const ReportData& data, const std::string& task);
// Score when the task's runs logged one, else the raw return; and its unit.
std::string TaskMetric(const ReportData& data, const std::string& task);
std::string MetricUnit(const std::string& metric);
// The summary of `method` among `summaries`; nullptr when it has none.
const MethodSummary* FindSummary(const std::vector<MethodSummary>& summaries,
                                 const std::string& method);

}  // namespace afb::reports
