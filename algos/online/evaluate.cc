#include "algos/online/evaluate.h"

#include <algorithm>
#include <cmath>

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

}  // namespace afb::online
