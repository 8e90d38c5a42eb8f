// AfdtTrainer: AFDT / AF-Imitation pretraining on an action-free dataset (facts.md §1.3, §1.5).
//
// Per update: a batch of B windows (uniform over training trajectories, right padding), L1 on
// the normalised Δ-state from the head tokens, AdamW (1e-4, weight decay 1e-4 on every
// parameter), linear warmup over 10k updates, global-norm clip 0.25. Trajectories are split
// 90/10 (SplitTrainValid); the validation loss is the same loss in eval mode on a fixed set of
// held-out windows, recorded at every checkpoint (3k, 5k, 10k, 15k, 30k, 50k and the last).
//
// Data parallelism: the batch is cut into `shards` equal parts, each with its own activation
// cache, dropout stream and gradient buffer; threads only decide who runs which shard, so a run
// gives the same numbers at any thread count.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "algos/nn/optim.h"
#include "algos/nn/task_team.h"
#include "algos/planners/afdt_model.h"
#include "core/binary_io.h"
#include "core/error.h"
#include "core/rng.h"
#include "datasets/action_free_view.h"
#include "datasets/window_sampler.h"

namespace afb::planners {

struct PretrainConfig {
  AfdtConfig model;  // state_dim is taken from the dataset when 0
  int batch_size = 64;
  int64_t updates = 50000;
  double lr = 1e-4;
  double weight_decay = 1e-4;
  int64_t warmup_steps = 10000;  // a cap: see warmup()
  double grad_clip = 0.25;
  double rtg_scale = 1.0;  // the task's (facts.md §1.3)
  std::vector<int64_t> checkpoints = {3000, 5000, 10000, 15000, 30000, 50000};
  int valid_batches = 8;  // held-out windows = valid_batches * batch_size
  uint64_t seed = 0;
  int shards = 2;   // batch parts (fixed: results do not depend on threads)
  int threads = 1;  // threads running the shards (not part of the hash)

  // Everything that changes the trained weights, for cache keys.
  // Linear warmup length actually used: min(warmup_steps, updates / 5). The paper warms up over
  // 10k of its 50k updates; shorter runs (the quick preset's 3k) keep that fifth instead of
  // ending while the learning rate is still a fraction of its target. In Describe(), so the
  // cache key follows it.
  int64_t warmup() const { return std::min(warmup_steps, updates / 5); }
  std::string Describe() const;
};

struct Checkpoint {
  int64_t update = 0;         // updates done
  double train_loss = 0;      // mean training loss over the updates since the previous checkpoint
  double valid_loss = 0;      // held-out loss, eval mode
  std::vector<float> params;  // the network's flat parameter buffer
};

// What the training schedule carries from update to update besides the trainer: the checkpoints
// recorded so far and the training-loss sum since the last one. Part of a saved training state
// (pretrain_state.h).
struct TrainProgress {
  std::vector<Checkpoint> checkpoints;
  double loss_sum = 0;  // over the updates since the last checkpoint
  int64_t loss_n = 0;
};

// The training schedule both planner trainers share: trainer.Step() until `updates`, a Checkpoint
// (mean train loss since the previous one, validation loss, weights) into state->checkpoints at
// every listed update and at the end. It continues from trainer.step() and `state`, so a trainer
// and progress restored from a saved state go on as if never stopped. progress(update, loss)
// after each step; then after(at_checkpoint), which may save the state and returns false to stop
// there (trainer.step() < updates tells the caller the training stopped early).
template <typename Trainer, typename Params>
void TrainWithCheckpoints(Trainer& trainer, const Params& params, std::vector<int64_t> checkpoints,
                          int64_t updates, const std::function<void(int64_t, double)>& progress,
                          TrainProgress* state, const std::function<bool(bool)>& after = {}) {
  std::erase_if(checkpoints, [&](int64_t c) { return c > updates; });
  if (checkpoints.empty() || *std::max_element(checkpoints.begin(), checkpoints.end()) != updates)
    checkpoints.push_back(updates);
  std::sort(checkpoints.begin(), checkpoints.end());
  size_t next = 0;
  while (next < checkpoints.size() && checkpoints[next] <= trainer.step()) ++next;
  while (trainer.step() < updates) {
    const double loss = trainer.Step();
    if (!std::isfinite(loss)) [[unlikely]]
      Fail("planner training diverged at update {}: the training loss is {}; nothing was saved",
           trainer.step(), loss);
    state->loss_sum += loss;
    ++state->loss_n;
    if (progress) progress(trainer.step(), loss);
    const bool at_checkpoint = next < checkpoints.size() && trainer.step() == checkpoints[next];
    if (at_checkpoint) {
      Checkpoint c;
      c.update = trainer.step();
      c.train_loss = state->loss_sum / double(state->loss_n);
      c.valid_loss = trainer.ValidationLoss();
      c.params.assign(params.params(), params.params() + params.size());
      state->checkpoints.push_back(std::move(c));
      state->loss_sum = 0;
      state->loss_n = 0;
      ++next;
    }
    if (after && !after(at_checkpoint)) return;
  }
}

// Each shard's dropout stream in a training state: the count, then the generators' states.
// LoadRngs refuses another count (afb::Error naming the reader's source).
void SaveRngs(const std::vector<Rng>& rngs, BinaryWriter* w);
void LoadRngs(BinaryReader* r, std::vector<Rng>* rngs);

// The trajectories an AFDT or AF-Imitation pretraining of `seed` trains and validates on (90/10).
inline data::TrainValidSplit AfdtSplit(const data::ActionFreeView& view, uint64_t seed) {
  return data::SplitTrainValidOrAll(view.num_trajectories(), SeedFor(seed, "afdt-split"));
}

class AfdtTrainer {
 public:
  // `view` must outlive the trainer.
  AfdtTrainer(const data::ActionFreeView& view, const PretrainConfig& config);
  ~AfdtTrainer();

  // One update on a fresh batch; returns its training loss.
  double Step();
  // The loss on the fixed held-out windows, eval mode.
  double ValidationLoss();
  // Runs config.updates updates (from the current step), recording a Checkpoint at every
  // listed update <= updates and at the last one. progress(update, loss) after every update.
  std::vector<Checkpoint> Train(const std::function<void(int64_t, double)>& progress = {});

  // The whole training state but the schedule's (TrainProgress): weights, AdamW's step count and
  // moments, the window sampler and each shard's dropout stream. LoadState takes what SaveState
  // wrote for the same config and dataset; anything else is an afb::Error, after which the
  // trainer is in an unknown state (make a new one).
  void SaveState(BinaryWriter* w) const;
  void LoadState(BinaryReader* r);

  int64_t step() const { return adam_.step(); }
  const PretrainConfig& config() const { return config_; }
  AfdtNet<float>& net() { return *net_; }
  const data::TrainValidSplit& split() const { return split_; }
  // Multiply-adds of one update (forward + backward ~ 3x the forward).
  int64_t MacsPerStep() const { return 3 * net_->ForwardMacs(config_.batch_size, K_); }

 private:
  double ShardLoss(int s, bool training, const data::WindowBatch& batch, int total_valid);
  void Targets(const data::WindowBatch& batch);

  const data::ActionFreeView& view_;
  PretrainConfig config_;
  int K_ = 0, D_ = 0, shard_b_ = 0;
  std::unique_ptr<AfdtNet<float>> net_;
  std::vector<std::unique_ptr<AfdtNet<float>>> shard_grads_;  // shards 1..: gradient buffers
  std::vector<AfdtCache<float>> caches_;                      // one per shard
  std::vector<Rng> dropout_rng_;                              // one per shard
  std::vector<double> shard_loss_;
  nn::Adam<float> adam_;
  data::TrainValidSplit split_;
  std::unique_ptr<data::WindowSampler> sampler_;
  data::WindowBatch batch_, valid_batch_;
  nn::Mat<float> states_, rtg_, target_, valid_, dpred_;  // (D|1 x B*K)
  std::unique_ptr<nn::TaskTeam> team_;
};

}  // namespace afb::planners
