// Random transitions for benchmarks and tests: which values a buffer holds does not change the
// work of an update, and a seeded fill keeps tests reproducible.
#pragma once

#include <cstdint>
#include <vector>

#include "algos/sac/replay_buffer.h"

namespace afb::sac {

// Adds n transitions: obs, next_obs ~ N(0, 1), actions ~ U(-1, 1), reward ~ N(0, 1),
// r_g ~ -U(0, 1), terminated with probability terminal_prob.
inline void AddRandomTransitions(ReplayBuffer* buf, int n, uint64_t seed, double terminal_prob) {
  Rng rng(seed);
  const int O = buf->obs_dim(), A = buf->act_dim();
  MatF obs(O, n), act(A, n), next(O, n);
  std::vector<float> rew(n), rg(n);
  std::vector<uint8_t> term(n);
  for (Eigen::Index i = 0; i < obs.size(); ++i) obs.data()[i] = float(rng.Normal());
  for (Eigen::Index i = 0; i < next.size(); ++i) next.data()[i] = float(rng.Normal());
  for (Eigen::Index i = 0; i < act.size(); ++i) act.data()[i] = float(rng.Uniform(-1, 1));
  for (int i = 0; i < n; ++i) {
    rew[i] = float(rng.Normal());
    rg[i] = -float(rng.Uniform());
    term[i] = rng.Uniform() < terminal_prob;
  }
  buf->Add(obs, act, rew.data(), next, term.data(), rg.data());
}

}  // namespace afb::sac
