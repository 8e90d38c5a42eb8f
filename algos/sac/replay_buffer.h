// Replay buffer for SAC: preallocated ring of transitions, seeded uniform sampling.
//
// A transition stores next_obs = the REAL observation after the step (on truncation and on
// termination the env's final_obs, never the reset observation) and the terminated flag;
// the SAC target bootstraps wherever terminated == 0 (truncated steps included).
#pragma once

#include <cstdint>
#include <functional>

#include "algos/nn/param_store.h"
#include "core/binary_io.h"
#include "core/rng.h"

namespace afb::sac {

using MatF = nn::Mat<float>;

// One training batch (B = batch size), columns = samples.
struct SacBatch {
  MatF obs;         // (obs_dim x B)
  MatF act;         // (act_dim x B)
  MatF reward;      // (1 x B) env reward r_e
  MatF next_obs;    // (obs_dim x B)
  MatF terminated;  // (1 x B) 1 where the episode ended in an MDP terminal state
  MatF r_g;         // (1 x B) guiding reward (0 when no planner)

  void Allocate(int obs_dim, int act_dim, int batch_size);
  int size() const { return int(obs.cols()); }
};

class ReplayBuffer {
 public:
  // Preallocates (and touches) capacity transitions.
  ReplayBuffer(int obs_dim, int act_dim, int64_t capacity);

  // Appends N transitions, one per column; overwrites the oldest when full.
  //   obs, next_obs (obs_dim x N), act (act_dim x N), reward, r_g (N; nullptr: 0, or pending
  //   when deferred, see DeferGuideRewards), terminated (N, 0/1).
  void Add(nn::CMatRef<float> obs, nn::CMatRef<float> act, const float* reward,
           nn::CMatRef<float> next_obs, const uint8_t* terminated, const float* r_g);

  // Fills batch (pre-sized by SacBatch::Allocate) with batch->size() indices drawn uniformly
  // with replacement by rng.UniformInt(size()).
  void Sample(Rng& rng, SacBatch* batch);

  // Deferred guide rewards, for a loop whose planner runs behind the env on another thread:
  // after DeferGuideRewards(fill_one), Add takes r_g = nullptr and leaves the new transitions'
  // r_g pending; FillGuideRewards sets the oldest pending ones, in the order they were added.
  // A Sample that draws a pending transition calls fill_one (which must fill at least one,
  // usually by waiting for the planner) until that transition is filled, so a batch reads
  // exactly the r_g it would have read had every r_g been known at Add. Save needs none pending.
  void DeferGuideRewards(std::function<void()> fill_one);
  void FillGuideRewards(const float* r_g, int n);
  int64_t pending_guide_rewards() const { return pending_; }

  int64_t size() const { return size_; }
  int64_t capacity() const { return capacity_; }
  int obs_dim() const { return obs_dim_; }
  int act_dim() const { return act_dim_; }

  // Contents for bitwise resume (only the filled part is written).
  void Save(BinaryWriter* w) const;
  void Load(BinaryReader* r);

 private:
  int obs_dim_, act_dim_;
  int64_t capacity_;
  int64_t size_ = 0;                // filled transitions
  int64_t next_ = 0;                // write position
  MatF obs_, act_, next_obs_;       // (dim x capacity)
  MatF reward_, r_g_, terminated_;  // (1 x capacity)
  std::function<void()> fill_one_;  // set: r_g is deferred
  int64_t pending_ = 0;             // the newest pending_ transitions have no r_g yet
};

}  // namespace afb::sac
