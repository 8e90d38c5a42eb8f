#include "algos/sac/replay_buffer.h"

#include "core/error.h"

namespace afb::sac {

void SacBatch::Allocate(int obs_dim, int act_dim, int batch_size) {
  obs.setZero(obs_dim, batch_size);
  act.setZero(act_dim, batch_size);
  reward.setZero(1, batch_size);
  next_obs.setZero(obs_dim, batch_size);
  terminated.setZero(1, batch_size);
  r_g.setZero(1, batch_size);
}

ReplayBuffer::ReplayBuffer(int obs_dim, int act_dim, int64_t capacity)
    : obs_dim_(obs_dim), act_dim_(act_dim), capacity_(capacity) {
  AFB_CHECK(obs_dim > 0 && act_dim > 0, "replay buffer dims {} x {}", obs_dim, act_dim);
  AFB_CHECK_GT(capacity, int64_t{0}, "replay buffer capacity");
  // setZero touches every page now, not during training
  obs_.setZero(obs_dim, capacity);
  act_.setZero(act_dim, capacity);
  next_obs_.setZero(obs_dim, capacity);
  reward_.setZero(1, capacity);
  r_g_.setZero(1, capacity);
  terminated_.setZero(1, capacity);
}

void ReplayBuffer::Add(nn::CMatRef<float> obs, nn::CMatRef<float> act, const float* reward,
                       nn::CMatRef<float> next_obs, const uint8_t* terminated, const float* r_g) {
  const Eigen::Index N = obs.cols();
  AFB_CHECK(obs.rows() == obs_dim_ && next_obs.rows() == obs_dim_ && act.rows() == act_dim_ &&
                act.cols() == N && next_obs.cols() == N,
            "ReplayBuffer::Add shapes: obs {}x{}, act {}x{}, next_obs {}x{} (dims {}, {})",
            obs.rows(), obs.cols(), act.rows(), act.cols(), next_obs.rows(), next_obs.cols(),
            obs_dim_, act_dim_);
  AFB_CHECK(!(fill_one_ && r_g), "ReplayBuffer::Add: guide rewards are deferred (pass nullptr)");
  if (fill_one_) {
    AFB_CHECK_LE(pending_ + N, capacity_, "ReplayBuffer::Add: pending guide rewards");
    pending_ += N;
  }
  for (Eigen::Index n = 0; n < N; ++n) {
    obs_.col(next_) = obs.col(n);
    act_.col(next_) = act.col(n);
    next_obs_.col(next_) = next_obs.col(n);
    reward_(0, next_) = reward[n];
    r_g_(0, next_) = r_g ? r_g[n] : 0.0f;
    terminated_(0, next_) = terminated[n] ? 1.0f : 0.0f;
    next_ = (next_ + 1) % capacity_;
    size_ = std::min(size_ + 1, capacity_);
  }
}

void ReplayBuffer::DeferGuideRewards(std::function<void()> fill_one) {
  AFB_CHECK(fill_one, "DeferGuideRewards: no fill function");
  fill_one_ = std::move(fill_one);
}

void ReplayBuffer::FillGuideRewards(const float* r_g, int n) {
  AFB_CHECK(n >= 0 && n <= pending_, "FillGuideRewards: {} rewards for {} pending", n, pending_);
  // the oldest pending transition sits pending_ slots behind the write position
  for (int k = 0; k < n; ++k) r_g_(0, (next_ - pending_ + k + capacity_) % capacity_) = r_g[k];
  pending_ -= n;
}

void ReplayBuffer::Sample(Rng& rng, SacBatch* b) {
  AFB_CHECK_GT(size_, int64_t{0}, "sampling from an empty replay buffer");
  AFB_CHECK(b->obs.rows() == obs_dim_ && b->act.rows() == act_dim_, "batch not allocated");
  for (int n = 0; n < b->size(); ++n) {
    const int64_t i = int64_t(rng.UniformInt(uint64_t(size_)));
    // pending: among the newest pending_ (age 0 = the last added)
    const int64_t age = (next_ - 1 - i + capacity_) % capacity_;
    while (age < pending_) {
      const int64_t before = pending_;
      fill_one_();
      AFB_CHECK_LT(pending_, before, "ReplayBuffer::Sample: fill_one filled nothing");
    }
    b->obs.col(n) = obs_.col(i);
    b->act.col(n) = act_.col(i);
    b->next_obs.col(n) = next_obs_.col(i);
    b->reward(0, n) = reward_(0, i);
    b->r_g(0, n) = r_g_(0, i);
    b->terminated(0, n) = terminated_(0, i);
  }
}

void ReplayBuffer::Save(BinaryWriter* w) const {
  AFB_CHECK_EQ(pending_, int64_t{0}, "ReplayBuffer::Save with pending guide rewards");
  w->Put<int32_t>(obs_dim_);
  w->Put<int32_t>(act_dim_);
  w->Put<int64_t>(capacity_);
  w->Put<int64_t>(size_);
  w->Put<int64_t>(next_);
  w->PutArray(obs_.data(), size_t(obs_dim_ * size_));
  w->PutArray(act_.data(), size_t(act_dim_ * size_));
  w->PutArray(next_obs_.data(), size_t(obs_dim_ * size_));
  w->PutArray(reward_.data(), size_t(size_));
  w->PutArray(r_g_.data(), size_t(size_));
  w->PutArray(terminated_.data(), size_t(size_));
}

void ReplayBuffer::Load(BinaryReader* r) {
  const auto od = r->Get<int32_t>(), ad = r->Get<int32_t>();
  const auto cap = r->Get<int64_t>(), size = r->Get<int64_t>(), next = r->Get<int64_t>();
  if (od != obs_dim_ || ad != act_dim_ || cap != capacity_)
    Fail("{}: replay buffer is {}x{} with capacity {}, this run has {}x{} with capacity {}",
         r->what(), od, ad, cap, obs_dim_, act_dim_, capacity_);
  if (size < 0 || size > cap || next < 0 || next >= cap)
    Fail("{}: corrupt replay buffer header (size {}, next {})", r->what(), size, next);
  size_ = size;
  next_ = next;
  pending_ = 0;  // saved with none pending
  r->GetArrayExact(obs_.data(), uint64_t(obs_dim_ * size_));
  r->GetArrayExact(act_.data(), uint64_t(act_dim_ * size_));
  r->GetArrayExact(next_obs_.data(), uint64_t(obs_dim_ * size_));
  r->GetArrayExact(reward_.data(), uint64_t(size_));
  r->GetArrayExact(r_g_.data(), uint64_t(size_));
  r->GetArrayExact(terminated_.data(), uint64_t(size_));
}

}  // namespace afb::sac
