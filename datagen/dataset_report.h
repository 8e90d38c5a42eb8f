// `afbench dataset report`: reports/datasets.md from the dataset files themselves: per dataset
// N, episodes (D4RL's split rule), episode-return mean ± std and normalized score, beside the
// published figures of D4RL's dataset of the same name where known, and how each was made (the
// file's afbench/recipe metadata).
#pragma once

#include <string>
#include <vector>

namespace afb::data {

struct DatasetsReportOptions {
  std::string out;                 // Markdown file ("" = stdout)
  std::vector<std::string> tasks;  // default: every locomotion, maze2d and antmaze task
};

// Finds each task's file in the dataset search folders (a missing one is listed as such).
void WriteDatasetsReport(const DatasetsReportOptions& options);

}  // namespace afb::data
