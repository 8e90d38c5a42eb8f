#include "algos/planners/aftt_trainer.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "algos/nn/gemm.h"
#include "algos/nn/serialize.h"
#include "core/error.h"

namespace afb::planners {

// The version of the training's arithmetic, part of the cache key: raised when the same config
// trains to other numbers (2: attention in blocks of 64 queries through oneDNN; 3: dropout masks
// by nn::DropoutMaskLanes), so that a planner cached by an older build is not taken for a new
// one (TtTrainerTest.TrainingNumbersAreThoseOfTheirArithmeticVersion tells when to raise it).
constexpr int kTtTrainArithmetic = 3;

std::string TtPretrainConfig::Describe() const {
  std::string ck;
  for (int64_t c : checkpoints) ck += fmt::format("{},", c);
  return fmt::format(
             "{} | B={} updates={} lr={} betas={},{} wd={} warmup={} final={} clip={} gamma={} "
             "ckpt={} "
             "valid={} seed={} shards={} arith={}",
             model.Describe(), batch_size, updates, lr, beta1, beta2, weight_decay, warmup_fraction,
             final_lr_ratio, grad_clip, discount, ck, valid_batches, seed, shards,
             kTtTrainArithmetic) +
         nn::GemmKeySuffix();
}

double WarmupCosineLr(double base_lr, int64_t update, int64_t warmup, int64_t total,
                      double final_ratio) {
  const double s = double(update + 1);
  if (s < double(warmup)) return base_lr * s / double(std::max<int64_t>(1, warmup));
  const double progress = (s - double(warmup)) / double(std::max<int64_t>(1, total - warmup));
  return base_lr * std::max(final_ratio, 0.5 * (1.0 + std::cos(M_PI * std::min(progress, 1.0))));
}

TtTokens TokenizeView(const data::ActionFreeView& view, int bins, double discount) {
  const int D = view.obs_dim(), M = D + 2;
  const int64_t n = view.size();
  AFB_CHECK(n > 0, "TokenizeView: the dataset has no transitions");
  AFB_CHECK(bins >= 2 && bins <= 32767, "TokenizeView: {} bins", bins);
  TtTokens t;
  // values: discounted future rewards inside each trajectory
  t.values.assign(n, 0.f);
  for (const auto& tr : view.trajectories())
    DiscountedFutureRewards(view.rewards().data() + tr.start, tr.length, discount,
                            t.values.data() + tr.start);
  // joined transitions (M x n), the bins fitted on all of them
  std::vector<float> joined(size_t(M) * n);
  for (int64_t i = 0; i < n; ++i) {
    std::copy(view.state(i), view.state(i) + D, joined.begin() + i * M);
    joined[i * M + D] = view.rewards()[i];
    joined[i * M + D + 1] = t.values[i];
  }
  t.disc = Discretizer::Fit(joined.data(), M, n, bins);
  t.tokens.resize(size_t(M) * n);
  for (int64_t i = 0; i < n; ++i)
    for (int d = 0; d < M; ++d) t.tokens[i * M + d] = int16_t(t.disc.Encode(d, joined[i * M + d]));
  return t;
}

TtTrainer::TtTrainer(const data::ActionFreeView& view, const TtPretrainConfig& config)
    : view_(view), config_(config) {
  if (config_.model.state_dim == 0) config_.model.state_dim = view.obs_dim();
  AFB_CHECK_EQ(config_.model.state_dim, view.obs_dim(), "TtTrainer: model state_dim vs dataset");
  AFB_CHECK(view.num_trajectories() > 0, "TtTrainer: the dataset has no trajectories");
  AFB_CHECK(config_.shards >= 1 && config_.batch_size % config_.shards == 0,
            "TtTrainer: batch size {} is not divisible into {} shards", config_.batch_size,
            config_.shards);
  AFB_CHECK(config_.updates >= 1, "TtTrainer: updates {} must be >= 1", config_.updates);
  M_ = config_.model.transition_dim();
  T_ = config_.model.context_len * M_ - 1;
  shard_b_ = config_.batch_size / config_.shards;
  const int B = config_.batch_size;

  // tokens and trajectory ends
  tok_ = TokenizeView(view, config_.model.bins, config_.discount);
  traj_end_.assign(view.size(), 0);
  for (const auto& tr : view.trajectories())
    std::fill(traj_end_.begin() + tr.start, traj_end_.begin() + tr.start + tr.length,
              tr.start + tr.length);

  // network, shard gradient buffers, caches, dropout streams, optimiser with decay groups
  net_ = std::make_unique<TtNet<float>>(config_.model);
  net_->Init(SeedFor(config_.seed, "aftt-init"));
  caches_.resize(config_.shards);
  for (int s = 0; s < config_.shards; ++s) {
    if (s > 0) shard_grads_.push_back(std::make_unique<TtNet<float>>(config_.model));
    net_->AllocateCache(&caches_[s], shard_b_, T_);
    dropout_rng_.emplace_back(SeedFor(config_.seed, fmt::format("aftt-dropout-{}", s)));
  }
  shard_loss_.assign(config_.shards, 0.0);
  for (const auto& e : net_->params().entries())
    if (TtNet<float>::Decayed(e.name)) decayed_.push_back(e.slice);
  nn::AdamConfig ac;
  ac.lr = config_.lr;
  ac.beta1 = config_.beta1;
  ac.beta2 = config_.beta2;
  ac.weight_decay = 0;  // decoupled decay applied per group in Step()
  adam_ = nn::Adam<float>(ac, net_->params().size());

  // 90/10 split by trajectories (all on both sides with under 10), window starts
  split_ = AfttSplit(view, config_.seed);
  auto starts = [&](const std::vector<int64_t>& ids, std::vector<int64_t>* out) {
    for (int64_t id : ids) {
      const auto& tr = view.trajectories()[id];
      for (int64_t i = 0; i + 1 < tr.length; ++i) out->push_back(tr.start + i);
    }
  };
  starts(split_.train, &train_starts_);
  starts(split_.valid, &valid_starts_);
  AFB_CHECK(!train_starts_.empty(),
            "TtTrainer: no training windows (every trajectory has a single transition)");
  if (valid_starts_.empty()) valid_starts_ = train_starts_;
  order_rng_ = Rng(SeedFor(config_.seed, "aftt-windows"));
  next_ = 0;
  starts_.assign(B, 0);
  tokens_.assign(size_t(T_) * B, 0);
  targets_.assign(size_t(T_) * B, -1);
  dlogits_.setZero(config_.model.bins, int64_t{T_} * B);
  if (config_.threads > 1) team_ = std::make_unique<nn::TaskTeam>(config_.threads);
}

TtTrainer::~TtTrainer() = default;

void TtTrainer::NextStarts(std::vector<int64_t>* starts) {
  for (int64_t& s : *starts) {
    if (next_ >= order_.size()) {
      // a new epoch: every training window once, in a fresh order (Fisher-Yates)
      order_.resize(train_starts_.size());
      for (size_t i = 0; i < order_.size(); ++i) order_[i] = int64_t(i);
      for (size_t i = order_.size(); i > 1; --i)
        std::swap(order_[i - 1], order_[order_rng_.UniformInt(i)]);
      next_ = 0;
    }
    s = train_starts_[order_[next_++]];
  }
}

void TtTrainer::FillWindows(const std::vector<int64_t>& starts, std::vector<int32_t>* tokens,
                            std::vector<int32_t>* targets) const {
  const int K = config_.model.context_len;
  for (size_t b = 0; b < starts.size(); ++b) {
    const int64_t s0 = starts[b], end = traj_end_[s0];
    // joined window: K transitions of M tokens, zero-padded past the trajectory's end
    auto joined = [&](int p, bool* real) {
      const int64_t i = s0 + p / M_;
      *real = i < end;
      return *real ? int32_t(tok_.tokens[i * M_ + p % M_]) : 0;
    };
    for (int p = 0; p < K * M_ - 1; ++p) {
      bool real_in, real_out;
      (*tokens)[b * T_ + p] = joined(p, &real_in);
      const int32_t next = joined(p + 1, &real_out);
      (*targets)[b * T_ + p] = real_out ? next : -1;
    }
  }
}

double TtTrainer::ShardLoss(int s, bool training, int total_valid) {
  const int cols = shard_b_ * T_, c0 = s * cols;
  TtCache<float>* cache = &caches_[s];
  const nn::ParamStore<float>& ps = net_->params();
  net_->Forward(ps, tokens_.data() + c0, training, dropout_rng_[s], cache);
  int shard_valid = 0;
  for (int i = 0; i < cols; ++i) shard_valid += targets_[c0 + i] >= 0;
  if (shard_valid == 0) return 0.0;
  const float share = float(shard_valid) / float(total_valid);
  auto dl = dlogits_.middleCols(c0, cols);
  if (training) dl.setZero();
  const float loss = nn::SoftmaxCrossEntropyLoss<float>(
      cache->logits, targets_.data() + c0,
      training ? nn::MatRef<float>(dl) : nn::NoInputGrad<float>(), share);
  if (training) {
    nn::ParamStore<float>* grads = s == 0 ? &net_->params() : &shard_grads_[s - 1]->params();
    grads->ZeroGrad();
    net_->Backward(ps, dl, cache, grads);
  }
  return double(loss) * share;
}

double TtTrainer::Step() {
  // batch
  NextStarts(&starts_);
  FillWindows(starts_, &tokens_, &targets_);
  int total_valid = 0;
  for (int32_t t : targets_) total_valid += t >= 0;
  total_valid = std::max(1, total_valid);
  // shards: forward, loss, backward
  auto run = [&](int s) { shard_loss_[s] = ShardLoss(s, true, total_valid); };
  if (team_)
    team_->Run(config_.shards, run);
  else
    for (int s = 0; s < config_.shards; ++s) run(s);
  // sum gradients, clip, decoupled decay on Linear weights, Adam with warmup + cosine
  nn::ParamStore<float>& ps = net_->params();
  using Arr = Eigen::Array<float, Eigen::Dynamic, 1>;
  Eigen::Map<Arr> g(ps.grads(), ps.size());
  for (const auto& sg : shard_grads_) g += Eigen::Map<const Arr>(sg->params().grads(), ps.size());
  nn::ClipGradNorm(ps.grads(), ps.size(), config_.grad_clip);
  const int64_t warmup = int64_t(std::llround(config_.warmup_fraction * double(config_.updates)));
  const double lr =
      WarmupCosineLr(config_.lr, adam_.step(), warmup, config_.updates, config_.final_lr_ratio);
  const float decay = float(1.0 - lr * config_.weight_decay);
  for (const nn::ParamSlice& s : decayed_) ps.Param(s) *= decay;
  adam_.Step(&ps, lr);
  double loss = 0;
  for (double l : shard_loss_) loss += l;
  return loss;
}

double TtTrainer::ValidationLoss() {
  // the same held-out windows every time: a fixed seeded draw
  Rng rng(SeedFor(config_.seed, "aftt-valid"));
  double sum = 0, count = 0;
  for (int v = 0; v < config_.valid_batches; ++v) {
    for (int64_t& s : starts_) s = valid_starts_[rng.UniformInt(valid_starts_.size())];
    FillWindows(starts_, &tokens_, &targets_);
    int total_valid = 0;
    for (int32_t t : targets_) total_valid += t >= 0;
    if (total_valid == 0) continue;
    double batch_loss = 0;
    for (int s = 0; s < config_.shards; ++s) batch_loss += ShardLoss(s, false, total_valid);
    sum += batch_loss * total_valid;
    count += total_valid;
  }
  return count > 0 ? sum / count : 0.0;
}

void TtTrainer::SaveState(BinaryWriter* w) const {
  nn::WriteParams(net_->params(), w);
  adam_.Save(w);
  w->PutVector(order_);
  w->Put<uint64_t>(next_);
  w->Put(order_rng_.state());
  SaveRngs(dropout_rng_, w);
}

void TtTrainer::LoadState(BinaryReader* r) {
  nn::ReadParams(r, &net_->params());
  adam_.Load(r);
  // the epoch's order: empty before the first batch, else a permutation of the windows
  std::vector<int64_t> order;
  r->GetVector(&order, train_starts_.size());
  const auto next = r->Get<uint64_t>();
  std::vector<bool> seen(train_starts_.size(), false);
  bool permutation = order.empty() || order.size() == train_starts_.size();
  for (int64_t i : order) {
    permutation = permutation && i >= 0 && i < int64_t(seen.size()) && !seen[i];
    if (permutation) seen[i] = true;
  }
  if (!permutation || next > order.size())
    Fail("{}: the window order in the state is not one over this dataset's {} training windows",
         r->what(), train_starts_.size());
  order_ = std::move(order);
  next_ = size_t(next);
  order_rng_.set_state(r->Get<Rng::State>());
  LoadRngs(r, &dropout_rng_);
}

std::vector<Checkpoint> TtTrainer::Train(const std::function<void(int64_t, double)>& progress) {
  TrainProgress state;
  TrainWithCheckpoints(*this, net_->params(), config_.checkpoints, config_.updates, progress,
                       &state);
  return state.checkpoints;
}

}  // namespace afb::planners
