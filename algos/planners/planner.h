// Planner: the contract between a pretrained state planner and the online loop
// (ARCHITECTURE.md "Central contracts"). Batched over N envs; columns are envs.
//
// Per env step the loop calls, in this order:
//   Plan(obs_t)              -> goal s~(t+1) for every env (obs_dim x N)
//   (the env steps)
//   Observe(obs_t+1, r_t)    append step t to each env's context, RTG -= r_t / rtg_scale
//   Reset(mask)              for envs whose episode ended (before the next Plan)
// No call allocates after Allocate().
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "core/binary_io.h"

namespace afb::planners {

class Planner {
 public:
  virtual ~Planner() = default;

  virtual int obs_dim() const = 0;
  virtual int num_envs() const = 0;
  // Short name: "afdt" | "imi".
  virtual std::string kind() const = 0;
  // sigma_D (obs_dim): the dataset's state std (+1e-6) that scales the guiding reward.
  virtual std::span<const float> state_std() const = 0;

  // Sizes every buffer for num_envs envs and resets all of them.
  virtual void Allocate(int num_envs) = 0;
  // Envs with env_mask[i] != 0 start an episode: context cleared, RTG = task target.
  virtual void Reset(std::span<const uint8_t> env_mask) = 0;
  // obs (obs_dim x N) raw observations at step t -> goal (obs_dim x N) raw s~(t+1).
  virtual void Plan(const float* obs, float* goal) = 0;
  // After the env step: obs_next (obs_dim x N) (unused by AFDT, whose context holds the
  // observation Plan saw), reward (N) raw env rewards.
  virtual void Observe(const float* obs_next, const float* reward) = 0;

  // Checkpointing: everything later Plan/Observe calls depend on (per-env context, caches,
  // sampling RNG), so a loop resumed from a checkpoint plans bitwise as one never interrupted.
  // LoadState needs a planner of the same kind, Allocate()d for the same number of envs; a
  // mismatch is an afb::Error naming it.
  virtual void SaveState(BinaryWriter& w) const = 0;
  virtual void LoadState(BinaryReader& r) = 0;
};

}  // namespace afb::planners
