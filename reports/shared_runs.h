// SAC's runs shared across the datasets of their env. SAC does not read the dataset, so a study
// runs it once per (env, seed): the SAC runs of halfcheetah-medium serve halfcheetah-medium-replay
// and halfcheetah-medium-expert, those of antmaze-umaze serve antmaze-umaze-diverse. A report
// shows them beside every such task as copies: a RunInfo whose `shared_from` names the task whose
// folders they are, and the folders' rows under the task they are shown beside, scored with that
// task's D4RL references. Each folder stays one run: the run folder lists, timing and the
// across-task pool count only the originals.
#pragma once

#include <string>
#include <vector>

#include "datasets/tasks.h"
#include "reports/run_folders.h"

namespace afb::reports {

// The method whose runs are shared: the one that reads no dataset.
inline constexpr const char* kSharedMethod = "SAC";

// Adds to `data` a copy of the SAC runs of another task on the same env to every task that has
// runs of other methods but none of SAC. A task's env is the task registry's (datasets/tasks.h),
// else its runs' config.json "env"; a task with no env known shares nothing. Of several tasks
// with SAC runs on the env, the one with the most SAC runs serves, the first in name order among
// equals. The copies' eval/normalized_score rows are the originals when both tasks have the same
// score references (every dataset of a locomotion or antmaze env does), else recomputed from
// eval/return with the receiving task's references (Rescore). LoadRunFolders calls it before
// sorting the runs.
void ShareSacRuns(ReportData& data);

// The task whose runs of `method` are shown beside `task`; "" when `task` has its own (or none).
std::string SharedFrom(const ReportData& data, const std::string& task, const std::string& method);
// "SAC: the runs of halfcheetah-medium; SAC does not read the dataset", one line per shared
// method of `task`, each starting with "- "; "" when none is shared.
std::string SharedNote(const ReportData& data, const std::string& task);

// `task`'s registry entry: by name or D4RL id, else the env of that name alone (EnvTask), else
// `env` alone when an env of that name has tasks; `found` false when none of them is known.
TaskSpec SpecOf(const std::string& task, const std::string& env, bool* found);

// The eval/normalized_score rows of `rows` replaced by `to`'s: one per eval/return row, that
// return scored with `to`'s references (none when `to` has no references).
void Rescore(std::vector<MetricRow>& rows, const TaskSpec& to);

}  // namespace afb::reports
