// TtTrainer: AFTT pretraining on an action-free dataset, as Faster-TT trains its GPT (facts.md §6)
// with the actions removed (§1.10 "planner" mode).
//
// Data: every transition becomes M = D + 2 tokens (state bins, reward bin, value bin) with one
// Discretizer fitted on all kept transitions (states, rewards and discounted future rewards).
// Windows start at every transition of a trajectory but its last, span K transitions, and are
// zero-padded past the trajectory's end; input = the first K*M - 1 tokens, target = the next
// token, targets inside padding are ignored (Faster-TT masks by the input position instead, so
// it also trains "the padding follows the last value"; afbench does not). Windows are visited in
// a fresh seeded order every epoch.
//
// Optimisation: AdamW (lr 6e-4, betas 0.9/0.95, weight decay 0.1 on Linear weights only), lr
// warmup over the first `warmup_fraction` of the updates (one epoch of 50 in Faster-TT) then
// cosine decay to 0.1x, global-norm clip 1.0, cross-entropy averaged over the valid targets.
// Batch 64 (Faster-TT: 256) and a fixed update count keep the CPU cost near AFDT's.
// Trajectories are split 90/10; the validation loss (eval mode, fixed held-out windows) is
// recorded at every checkpoint. Shards as in AfdtTrainer: results do not depend on threads.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "algos/nn/optim.h"
#include "algos/nn/task_team.h"
#include "algos/planners/afdt_trainer.h"
#include "algos/planners/aftt_model.h"
#include "core/binary_io.h"
#include "core/rng.h"
#include "datasets/action_free_view.h"
#include "datasets/window_sampler.h"

namespace afb::planners {

struct TtPretrainConfig {
  TtConfig model;  // state_dim is taken from the dataset when 0
  int batch_size = 64;
  int64_t updates = 50000;
  double lr = 6e-4;
  double beta1 = 0.9, beta2 = 0.95;
  double weight_decay = 0.1;
  double warmup_fraction = 0.02;  // of the updates
  double final_lr_ratio = 0.1;
  double grad_clip = 1.0;
  double discount = 0.99;  // value tokens
  std::vector<int64_t> checkpoints = {3000, 5000, 10000, 15000, 30000, 50000};
  int valid_batches = 8;
  uint64_t seed = 0;
  int shards = 2;
  int threads = 1;  // not part of the hash

  std::string Describe() const;
};

// The trajectories an AFTT pretraining of `seed` trains and validates on (90/10).
inline data::TrainValidSplit AfttSplit(const data::ActionFreeView& view, uint64_t seed) {
  return data::SplitTrainValidOrAll(view.num_trajectories(), SeedFor(seed, "aftt-split"));
}

// Faster-TT's GPTScheduler in updates: step s = update + 1; s < W: s / W; after: cosine from 1
// to final_ratio over the remaining updates (never below final_ratio).
double WarmupCosineLr(double base_lr, int64_t update, int64_t warmup, int64_t total,
                      double final_ratio);

// The token stream of a view: (M x size) bins, transition i at column i.
struct TtTokens {
  Discretizer disc;             // M dims: states, reward, value
  std::vector<int16_t> tokens;  // (M x size)
  std::vector<float> values;    // (size) discounted future rewards
};
TtTokens TokenizeView(const data::ActionFreeView& view, int bins, double discount);

class TtTrainer {
 public:
  // `view` must outlive the trainer.
  TtTrainer(const data::ActionFreeView& view, const TtPretrainConfig& config);
  ~TtTrainer();

  double Step();
  double ValidationLoss();
  std::vector<Checkpoint> Train(const std::function<void(int64_t, double)>& progress = {});

  // The whole training state but the schedule's (TrainProgress): weights, Adam's step count and
  // moments, this epoch's window order, the position in it and its generator, each shard's
  // dropout stream. LoadState takes what SaveState wrote for the same config and dataset;
  // anything else is an afb::Error, after which the trainer is in an unknown state.
  void SaveState(BinaryWriter* w) const;
  void LoadState(BinaryReader* r);

  int64_t step() const { return adam_.step(); }
  const TtPretrainConfig& config() const { return config_; }
  TtNet<float>& net() { return *net_; }
  const Discretizer& discretizer() const { return tok_.disc; }
  int64_t MacsPerStep() const { return 3 * net_->ForwardMacs(config_.batch_size, T_); }

  // Fills `tokens`/`targets` (T x B) with windows starting at `starts` (global transition
  // indices; for tests and validation).
  void FillWindows(const std::vector<int64_t>& starts, std::vector<int32_t>* tokens,
                   std::vector<int32_t>* targets) const;

 private:
  double ShardLoss(int s, bool training, int total_valid);
  void NextStarts(std::vector<int64_t>* starts);

  const data::ActionFreeView& view_;
  TtPretrainConfig config_;
  int M_ = 0, T_ = 0, shard_b_ = 0;
  TtTokens tok_;
  std::vector<int64_t> traj_end_;  // (size) one past the last transition of i's trajectory
  std::unique_ptr<TtNet<float>> net_;
  std::vector<std::unique_ptr<TtNet<float>>> shard_grads_;
  std::vector<TtCache<float>> caches_;
  std::vector<Rng> dropout_rng_;
  std::vector<double> shard_loss_;
  std::vector<nn::ParamSlice> decayed_;
  nn::Adam<float> adam_;
  data::TrainValidSplit split_;
  std::vector<int64_t> train_starts_, valid_starts_;  // window starts (global indices)
  std::vector<int64_t> order_;                        // this epoch's order over train_starts_
  size_t next_ = 0;
  Rng order_rng_;
  std::vector<int64_t> starts_;
  std::vector<int32_t> tokens_, targets_;  // (T x B)
  nn::Mat<float> dlogits_;                 // (V x T*B)
  std::unique_ptr<nn::TaskTeam> team_;
};

}  // namespace afb::planners
