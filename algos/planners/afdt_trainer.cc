#include "algos/planners/afdt_trainer.h"

#include <fmt/format.h>

#include <algorithm>

#include "algos/nn/gemm.h"
#include "algos/nn/serialize.h"
#include "core/error.h"

namespace afb::planners {

// The version of the training's arithmetic, part of the cache key: raised when the same config
// trains to other numbers (AfdtTrainerTest.TrainingNumbersAreThoseOfTheirArithmeticVersion tells),
// so that a planner cached by an older build is not taken for a new one. Version 1 adds nothing
// to the key: the planners cached before the key named it keep their keys.
constexpr int kAfdtTrainArithmetic = 1;

std::string PretrainConfig::Describe() const {
  std::string ck;
  for (int64_t c : checkpoints) ck += fmt::format("{},", c);
  return fmt::format(
             "{} | B={} updates={} lr={} wd={} warmup={} clip={} rtg_scale={} ckpt={} valid={} "
             "seed={} shards={}",
             model.Describe(), batch_size, updates, lr, weight_decay, warmup(), grad_clip,
             rtg_scale, ck, valid_batches, seed, shards) +
         (kAfdtTrainArithmetic > 1 ? fmt::format(" arith={}", kAfdtTrainArithmetic)
                                   : std::string()) +
         nn::GemmKeySuffix();
}

AfdtTrainer::AfdtTrainer(const data::ActionFreeView& view, const PretrainConfig& config)
    : view_(view), config_(config) {
  if (config_.model.state_dim == 0) config_.model.state_dim = view.obs_dim();
  AFB_CHECK_EQ(config_.model.state_dim, view.obs_dim(), "AfdtTrainer: model state_dim vs dataset");
  AFB_CHECK(view.num_trajectories() > 0, "AfdtTrainer: the dataset has no trajectories");
  AFB_CHECK(config_.shards >= 1 && config_.batch_size % config_.shards == 0,
            "AfdtTrainer: batch size {} is not divisible into {} shards", config_.batch_size,
            config_.shards);
  AFB_CHECK(config_.updates >= 1, "AfdtTrainer: updates {} must be >= 1", config_.updates);
  // timesteps index the embedding table (checked here: a throw inside a shard thread would abort)
  int64_t longest = 0;
  for (const auto& t : view.trajectories()) longest = std::max(longest, t.length);
  AFB_CHECK(longest <= config_.model.max_timestep,
            "AfdtTrainer: a trajectory of {} steps exceeds the {}-entry timestep table", longest,
            config_.model.max_timestep);
  K_ = config_.model.context_len;
  D_ = config_.model.state_dim;
  shard_b_ = config_.batch_size / config_.shards;
  const int B = config_.batch_size;

  // network, per-shard gradient buffers, caches and dropout streams
  net_ = std::make_unique<AfdtNet<float>>(config_.model);
  net_->Init(SeedFor(config_.seed, "afdt-init"));
  caches_.resize(config_.shards);
  for (int s = 0; s < config_.shards; ++s) {
    if (s > 0) shard_grads_.push_back(std::make_unique<AfdtNet<float>>(config_.model));
    net_->AllocateCache(&caches_[s], shard_b_, K_);
    dropout_rng_.emplace_back(SeedFor(config_.seed, fmt::format("afdt-dropout-{}", s)));
  }
  shard_loss_.assign(config_.shards, 0.0);
  adam_ = nn::Adam<float>(nn::AdamWConfig(config_.lr, config_.weight_decay), net_->params().size());

  // 90/10 split by trajectories; with under 10 trajectories both sides use all of them
  split_ = AfdtSplit(view, config_.seed);
  data::WindowSampler::Options o;
  o.context_len = K_;
  o.rtg_scale = config_.rtg_scale;
  sampler_ = std::make_unique<data::WindowSampler>(view, split_.train, o,
                                                   SeedFor(config_.seed, "afdt-windows"));
  batch_.Allocate(D_, K_, B);
  valid_batch_.Allocate(D_, K_, B);
  target_.setZero(D_, B * K_);
  valid_.setZero(1, B * K_);
  dpred_.setZero(D_, B * K_);
  if (config_.threads > 1) team_ = std::make_unique<nn::TaskTeam>(config_.threads);
}

AfdtTrainer::~AfdtTrainer() = default;

void AfdtTrainer::Targets(const data::WindowBatch& batch) {
  DeltaTargets<float>(D_, config_.batch_size, K_, batch.states.data(), batch.mask.data(),
                      view_.state_std().data(), view_.delta_mean().data(), view_.delta_std().data(),
                      target_, valid_);
}

// Forward (and backward when training) of shard s; returns its summed-loss share.
double AfdtTrainer::ShardLoss(int s, bool training, const data::WindowBatch& batch,
                              int total_valid) {
  const int cols = shard_b_ * K_, c0 = s * cols;
  nn::CMatMap<float> states(batch.states.data() + int64_t{c0} * D_, D_, cols);
  nn::CMatMap<float> rtg(batch.returns_to_go.data() + c0, 1, cols);
  const int32_t* ts = batch.timesteps.data() + c0;
  AfdtCache<float>* cache = &caches_[s];
  const nn::ParamStore<float>& ps = net_->params();
  net_->Forward(ps, states, rtg, ts, training, dropout_rng_[s], cache);
  // masked L1, scaled so the shards add up to the mean over the whole batch
  const auto valid = valid_.middleCols(c0, cols);
  const int shard_valid = int(valid.sum());
  if (shard_valid == 0) return 0.0;
  const float share = float(shard_valid) / float(total_valid);
  auto dpred = dpred_.middleCols(c0, cols);
  if (training) dpred.setZero();
  const float loss = nn::MaskedL1Loss<float>(
      cache->pred, target_.middleCols(c0, cols), valid,
      training ? nn::MatRef<float>(dpred) : nn::NoInputGrad<float>(), share);
  if (training) {
    nn::ParamStore<float>* grads = s == 0 ? &net_->params() : &shard_grads_[s - 1]->params();
    grads->ZeroGrad();
    net_->Backward(ps, states, rtg, ts, dpred, cache, grads);
  }
  return double(loss) * share;
}

double AfdtTrainer::Step() {
  // batch and targets
  sampler_->Sample(&batch_);
  Targets(batch_);
  const int total_valid = std::max(1, int(valid_.sum()));
  // shards in parallel: forward, loss, backward into each shard's gradient buffer
  auto run = [&](int s) { shard_loss_[s] = ShardLoss(s, true, batch_, total_valid); };
  if (team_)
    team_->Run(config_.shards, run);
  else
    for (int s = 0; s < config_.shards; ++s) run(s);
  // sum the gradients, clip, AdamW with warmup
  nn::ParamStore<float>& ps = net_->params();
  using Arr = Eigen::Array<float, Eigen::Dynamic, 1>;
  Eigen::Map<Arr> g(ps.grads(), ps.size());
  for (const auto& sg : shard_grads_) g += Eigen::Map<const Arr>(sg->params().grads(), ps.size());
  nn::ClipGradNorm(ps.grads(), ps.size(), config_.grad_clip);
  adam_.Step(&ps, nn::WarmupLr(config_.lr, adam_.step(), config_.warmup()));
  double loss = 0;
  for (double l : shard_loss_) loss += l;
  return loss;
}

double AfdtTrainer::ValidationLoss() {
  // the same held-out windows every time: a fresh sampler with a fixed seed
  data::WindowSampler::Options o = sampler_->options();
  data::WindowSampler vs(view_, split_.valid, o, SeedFor(config_.seed, "afdt-valid"));
  double sum = 0, count = 0;
  for (int v = 0; v < config_.valid_batches; ++v) {
    vs.Sample(&valid_batch_);
    Targets(valid_batch_);
    const int total_valid = int(valid_.sum());
    if (total_valid == 0) continue;
    double batch_loss = 0;
    for (int s = 0; s < config_.shards; ++s)
      batch_loss += ShardLoss(s, false, valid_batch_, total_valid);
    sum += batch_loss * total_valid;
    count += total_valid;
  }
  return count > 0 ? sum / count : 0.0;
}

void SaveRngs(const std::vector<Rng>& rngs, BinaryWriter* w) {
  w->Put<uint64_t>(rngs.size());
  for (const Rng& r : rngs) w->Put(r.state());
}

void LoadRngs(BinaryReader* r, std::vector<Rng>* rngs) {
  const auto n = r->Get<uint64_t>();
  if (n != rngs->size())
    Fail("{}: the state holds {} dropout streams, the trainer has {} shards", r->what(), n,
         rngs->size());
  for (Rng& g : *rngs) g.set_state(r->Get<Rng::State>());
}

void AfdtTrainer::SaveState(BinaryWriter* w) const {
  nn::WriteParams(net_->params(), w);
  adam_.Save(w);
  sampler_->SaveState(w);
  SaveRngs(dropout_rng_, w);
}

void AfdtTrainer::LoadState(BinaryReader* r) {
  nn::ReadParams(r, &net_->params());
  adam_.Load(r);
  sampler_->LoadState(r);
  LoadRngs(r, &dropout_rng_);
}

std::vector<Checkpoint> AfdtTrainer::Train(const std::function<void(int64_t, double)>& progress) {
  TrainProgress state;
  TrainWithCheckpoints(*this, net_->params(), config_.checkpoints, config_.updates, progress,
                       &state);
  return state.checkpoints;
}

}  // namespace afb::planners
