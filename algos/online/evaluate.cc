#include "algos/online/evaluate.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "algos/planners/planner.h"
#include "core/binary_io.h"
#include "core/csv.h"

namespace afb::online {

EvalResult Evaluate(envs::BatchedEnv& env, uint64_t seed, const BatchPolicy& policy,
                    const StepHook& after_step) {
  const int n = env.num_envs();
  envs::StepBatch batch = env.MakeBatch();
  nn::Mat<float> actions(env.spec().act_dim, n);
  env.Reset(seed, &batch);

  EvalResult r;
  r.returns.assign(n, 0.0);
  r.lengths.assign(n, 0);
  r.success.assign(n, 0.0);
  std::vector<uint8_t> done(n, 0);
  int remaining = n;
  // Step the whole batch until every env's first episode has ended; later episodes of an env
  // that already finished are ignored.
  while (remaining > 0) {
    policy(batch.obs, actions);
    env.Step(actions, &batch);
    if (after_step) after_step(batch);
    for (int i = 0; i < n; ++i) {
      if (done[i]) continue;
      r.returns[i] += batch.reward[i];
      r.lengths[i] = batch.elapsed[i];
      r.success[i] = std::max<double>(r.success[i], batch.success[i]);
      if (batch.terminated[i] || batch.truncated[i]) {
        done[i] = 1;
        --remaining;
      }
    }
  }
  double sum = 0, sum_sq = 0, succ = 0, len = 0;
  for (int i = 0; i < n; ++i) {
    sum += r.returns[i];
    sum_sq += r.returns[i] * r.returns[i];
    succ += r.success[i];
    len += r.lengths[i];
  }
  r.mean_return = sum / n;
  r.std_return = std::sqrt(std::max(0.0, sum_sq / n - r.mean_return * r.mean_return));
  r.success_rate = succ / n;
  r.mean_length = len / n;
  return r;
}

EvalResult EvaluateWithPaths(envs::BatchedEnv& env, uint64_t seed, const BatchPolicy& policy,
                             planners::Planner* planner, int num_train_envs,
                             const std::string& method_name, std::string* csv) {
  const int E = env.num_envs();
  // the agent's position in a maze observation: dims 0 and 1
  const auto xy = [](const float* obs) { return std::array<float, 2>{obs[0], obs[1]}; };
  std::vector<std::vector<std::array<float, 2>>> path(E);
  std::vector<std::array<float, 2>> targets;
  std::vector<uint8_t> done(E, 0);
  BinaryWriter saved;
  std::vector<float> goal0(env.spec().obs_dim);
  if (planner) {
    planner->SaveState(saved);
    planner->Allocate(1);
  }
  auto eval_policy = [&](nn::CMatRef<float> o, nn::MatRef<float> a) {
    for (int i = 0; i < E; ++i)
      if (path[i].empty()) path[i].push_back(xy(o.col(i).data()));
    if (planner && !done[0]) {
      planner->Plan(o.col(0).data(), goal0.data());
      targets.push_back(xy(goal0.data()));
    }
    policy(o, a);
  };
  auto after_step = [&](const envs::StepBatch& b) {
    for (int i = 0; i < E; ++i) {
      if (done[i]) continue;
      path[i].push_back(xy(b.final_obs.col(i).data()));
      if (i == 0 && planner) planner->Observe(b.final_obs.col(0).data(), &b.reward[0]);
      done[i] = b.terminated[i] || b.truncated[i];
    }
  };
  EvalResult ev = Evaluate(env, seed, eval_policy, after_step);
  if (planner) {
    planner->Allocate(num_train_envs);
    BinaryReader r(saved.bytes(), "planner state");
    planner->LoadState(r);
  }
  *csv = std::string(kTrajectoriesHeader) + "\n";
  for (int i = 0; i < E; ++i)
    for (size_t k = 0; k < path[i].size(); ++k) {
      *csv +=
          fmt::format("{},{},{},{},{},", CsvField(method_name), i, k, path[i][k][0], path[i][k][1]);
      if (i == 0 && k < targets.size() && k + 1 < path[i].size())
        *csv += fmt::format("{},{}", targets[k][0], targets[k][1]);
      else
        *csv += ",";
      *csv += "\n";
    }
  return ev;
}

}  // namespace afb::online
