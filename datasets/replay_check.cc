#include "datasets/replay_check.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"
#include "envs/env.h"

namespace afb::data {

ReplayResult ReplayObservations(const OfflineDataset& data, const std::string& env_name,
                                int num_rows) {
  // One env of the task; the dataset must match its dims.
  envs::BatchedEnv env(env_name, 1);
  const envs::EnvSpec& spec = env.spec();
  if (data.obs_dim != spec.obs_dim || data.nq != spec.nq || data.nv != spec.nv)
    Fail("cannot replay: dataset has obs {} / qpos {} / qvel {}, env {} has {} / {} / {}",
         data.obs_dim, data.nq, data.nv, env_name, spec.obs_dim, spec.nq, spec.nv);
  AFB_CHECK(!data.observations.empty() && !data.qpos.empty() && !data.qvel.empty(),
            "replay needs observations, infos/qpos and infos/qvel");
  ReplayResult result;
  if (data.size == 0 || num_rows <= 0) return result;

  // Rows spread evenly over the file, first and last included.
  const int64_t rows = std::min<int64_t>(num_rows, data.size);
  std::vector<double> qpos(spec.nq), qvel(spec.nv);
  std::vector<float> obs(spec.obs_dim);
  for (int64_t r = 0; r < rows; ++r) {
    const int64_t i = rows == 1 ? 0 : r * (data.size - 1) / (rows - 1);
    // Set the stored physics state, observe, compare with the stored observation.
    for (int k = 0; k < spec.nq; ++k) qpos[k] = data.qpos[i * spec.nq + k];
    for (int k = 0; k < spec.nv; ++k) qvel[k] = data.qvel[i * spec.nv + k];
    env.SetPhysicsState(0, qpos.data(), qvel.data());
    env.Observe(0, obs.data());
    const float* stored = data.observation(i);
    for (int d = 0; d < spec.obs_dim; ++d) {
      const double err = std::abs(static_cast<double>(obs[d]) - stored[d]);
      if (err > result.max_abs_error || result.worst_row < 0) {
        result.max_abs_error = std::max(result.max_abs_error, err);
        result.worst_row = i;
        result.worst_dim = d;
      }
    }
    ++result.rows_checked;
  }
  return result;
}

DatasetCheck MakeReplayCheck(const std::string& env_name, int num_rows, double tolerance) {
  return [=](const std::string& path, const OfflineDataset& d, ValidationReport* report) {
    if (d.qpos.empty() || d.qvel.empty()) {
      report->notes.push_back("no infos/qpos and infos/qvel: env replay not checked");
      return;
    }
    const ReplayResult r = ReplayObservations(d, env_name, num_rows);
    const std::string text =
        fmt::format("env replay of {} rows through {}: max abs error {:.3g} (row {}, dim {})",
                    r.rows_checked, env_name, r.max_abs_error, r.worst_row, r.worst_dim);
    report->notes.push_back(text);
    if (r.max_abs_error > tolerance)
      report->problems.push_back(fmt::format(
          "{}: observations do not match infos/qpos, infos/qvel replayed through env {}: max "
          "abs error {:.3g} at row {}, dim {} (tolerance {})",
          path, env_name, r.max_abs_error, r.worst_row, r.worst_dim, tolerance));
  };
}

}  // namespace afb::data
