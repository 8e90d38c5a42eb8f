#include "datasets/window_sampler.h"

#include <algorithm>
#include <numeric>
#include <utility>

#include "core/error.h"

namespace afb::data {
namespace {

// Fisher-Yates with afb::Rng, so orders are identical on every platform.
void Shuffle(std::vector<int64_t>* v, Rng* rng) {
  for (size_t i = v->size(); i > 1; --i) {
    const size_t j = rng->UniformInt(i);
    std::swap((*v)[i - 1], (*v)[j]);
  }
}

}  // namespace

void WindowBatch::Allocate(int obs_dim_in, int context_len_in, int batch_size_in) {
  AFB_CHECK_GT(obs_dim_in, 0);
  AFB_CHECK_GT(context_len_in, 0);
  AFB_CHECK_GT(batch_size_in, 0);
  obs_dim = obs_dim_in;
  context_len = context_len_in;
  batch_size = batch_size_in;
  const size_t kb = static_cast<size_t>(context_len) * batch_size;
  states.assign(kb * obs_dim, 0.0f);
  returns_to_go.assign(kb, 0.0f);
  timesteps.assign(kb, 0);
  mask.assign(kb, 0.0f);
  trajectory.assign(batch_size, 0);
  start.assign(batch_size, 0);
}

WindowSampler::WindowSampler(const ActionFreeView& view, std::vector<int64_t> trajectory_ids,
                             const Options& options, uint64_t seed)
    : view_(&view), order_(std::move(trajectory_ids)), options_(options), rng_(seed) {
  if (order_.empty()) Fail("window sampler: no trajectories to sample from");
  AFB_CHECK_GT(options_.context_len, 0);
  AFB_CHECK(options_.rtg_scale > 0, "rtg_scale = {}", options_.rtg_scale);
  for (int64_t id : order_)
    AFB_CHECK(id >= 0 && id < view.num_trajectories(), "trajectory {} of {}", id,
              view.num_trajectories());
  Shuffle(&order_, &rng_);
}

int64_t WindowSampler::NextTrajectory() {
  // A new epoch: a fresh order over the same trajectories.
  if (next_ == order_.size()) {
    Shuffle(&order_, &rng_);
    next_ = 0;
    ++epoch_;
  }
  return order_[next_++];
}

void WindowSampler::SaveState(BinaryWriter* w) const {
  w->PutVector(order_);
  w->Put<uint64_t>(next_);
  w->Put<int64_t>(epoch_);
  w->Put(rng_.state());
}

void WindowSampler::LoadState(BinaryReader* r) {
  std::vector<int64_t> order;
  r->GetVector(&order, order_.size());
  // the same trajectories in another order
  std::vector<int64_t> have = order_, got = order;
  std::sort(have.begin(), have.end());
  std::sort(got.begin(), got.end());
  if (got != have)
    Fail("{}: the window sampler's state is for other trajectories ({} of them, not {})", r->what(),
         order.size(), order_.size());
  const auto next = r->Get<uint64_t>();
  const auto epoch = r->Get<int64_t>();
  if (next > order.size() || epoch < 0)
    Fail("{}: the window sampler's state is corrupt (position {} of {}, epoch {})", r->what(), next,
         order.size(), epoch);
  const auto state = r->Get<Rng::State>();
  order_ = std::move(order);
  next_ = static_cast<size_t>(next);
  epoch_ = epoch;
  rng_.set_state(state);
}

void WindowSampler::Sample(WindowBatch* batch) {
  AFB_CHECK_EQ(batch->obs_dim, view_->obs_dim(), "batch allocated for another obs_dim");
  AFB_CHECK_EQ(batch->context_len, options_.context_len, "batch allocated for another K");
  for (int b = 0; b < batch->batch_size; ++b) FillWindow(NextTrajectory(), b, batch);
}

void WindowSampler::FillWindow(int64_t trajectory_index, int b, WindowBatch* batch) {
  const Trajectory& t = view_->trajectories()[trajectory_index];
  const int K = options_.context_len;
  const int D = view_->obs_dim();

  // Window: K steps from a uniform start, or the whole short trajectory from step 0.
  const int64_t si = t.length >= K ? static_cast<int64_t>(rng_.UniformInt(t.length - K + 1)) : 0;
  const int real = static_cast<int>(std::min<int64_t>(K, t.length));
  batch->trajectory[b] = trajectory_index;
  batch->start[b] = si;

  // Real steps: states (normalised), returns-to-go (scaled), absolute timesteps, mask 1.
  const auto mean = view_->state_mean();
  const auto stddev = view_->state_std();
  const auto rtg = view_->returns_to_go();
  const float inv_scale = static_cast<float>(1.0 / options_.rtg_scale);
  float* states = batch->states.data() + static_cast<size_t>(D) * K * b;
  float* rtg_out = batch->returns_to_go.data() + static_cast<size_t>(K) * b;
  int32_t* ts = batch->timesteps.data() + static_cast<size_t>(K) * b;
  float* mask = batch->mask.data() + static_cast<size_t>(K) * b;
  for (int k = 0; k < real; ++k) {
    const int64_t i = t.start + si + k;
    const float* s = view_->state(i);
    float* out = states + static_cast<size_t>(D) * k;
    if (options_.normalize_states) {
      for (int d = 0; d < D; ++d) out[d] = (s[d] - mean[d]) / stddev[d];
    } else {
      for (int d = 0; d < D; ++d) out[d] = s[d];
    }
    rtg_out[k] = rtg[i] * inv_scale;
    ts[k] = static_cast<int32_t>(si + k);
    mask[k] = 1.0f;
  }

  // Right padding: zeros, timesteps continue k = real..K-1, mask 0.
  for (int k = real; k < K; ++k) {
    std::fill_n(states + static_cast<size_t>(D) * k, D, 0.0f);
    rtg_out[k] = 0.0f;
    ts[k] = k;
    mask[k] = 0.0f;
  }
}

TrainValidSplit SplitTrainValid(int64_t num_trajectories, uint64_t seed) {
  AFB_CHECK_GE(num_trajectories, 0);
  std::vector<int64_t> ids(num_trajectories);
  std::iota(ids.begin(), ids.end(), 0);
  Rng rng(seed);
  Shuffle(&ids, &rng);
  const int64_t num_train = num_trajectories / 10 * 9;
  TrainValidSplit split;
  split.train.assign(ids.begin(), ids.begin() + num_train);
  split.valid.assign(ids.begin() + num_train, ids.end());
  return split;
}

TrainValidSplit SplitTrainValidOrAll(int64_t num_trajectories, uint64_t seed) {
  TrainValidSplit split = SplitTrainValid(num_trajectories, seed);
  if (split.train.empty() || split.valid.empty()) {
    split.train.resize(num_trajectories);
    std::iota(split.train.begin(), split.train.end(), 0);
    split.valid = split.train;
  }
  return split;
}

}  // namespace afb::data
