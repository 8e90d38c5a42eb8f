#include "datasets/action_free_view.h"

#include <cmath>
#include <utility>

#include "core/binary_io.h"
#include "core/error.h"

namespace afb::data {
namespace {

std::string MetaString(const Metadata& m, const char* key) {
  const auto it = m.find(key);
  if (it == m.end()) return "";
  const auto* s = std::get_if<std::string>(&it->second);
  return s ? *s : "";
}

}  // namespace

std::vector<Trajectory> FindTrajectories(std::span<const uint8_t> terminals,
                                         std::span<const uint8_t> timeouts,
                                         std::span<const float> rewards, int64_t* kept) {
  AFB_CHECK_EQ(terminals.size(), timeouts.size());
  AFB_CHECK_EQ(terminals.size(), rewards.size());
  std::vector<Trajectory> out;
  Trajectory current;
  for (size_t i = 0; i < terminals.size(); ++i) {
    // Append transition i; close the trajectory at a terminal or a timeout.
    ++current.length;
    current.episode_return += rewards[i];
    if (terminals[i] || timeouts[i]) {
      current.terminated = terminals[i] != 0;
      out.push_back(current);
      current = Trajectory{};
      current.start = static_cast<int64_t>(i) + 1;
    }
  }
  // The unterminated tail (current) is dropped.
  if (kept) *kept = current.start;
  return out;
}

ActionFreeView::ActionFreeView(const OfflineDataset& data)
    : obs_dim_(data.obs_dim),
      states_(data.observations),
      rewards_(data.rewards),
      terminals_(data.terminals),
      timeouts_(data.timeouts),
      task_(MetaString(data.metadata, kMetaTask)) {
  Build(data.size);
}

ActionFreeView::ActionFreeView(OfflineDataset&& data)
    : obs_dim_(data.obs_dim),
      states_(std::move(data.observations)),
      rewards_(std::move(data.rewards)),
      terminals_(std::move(data.terminals)),
      timeouts_(std::move(data.timeouts)),
      task_(MetaString(data.metadata, kMetaTask)) {
  data = OfflineDataset{};  // actions and the rest are gone with it
  Build(static_cast<int64_t>(rewards_.size()));
}

void ActionFreeView::Build(int64_t file_size) {
  // Inputs: one state column and one reward/flag per transition.
  if (obs_dim_ <= 0 || states_.size() != static_cast<size_t>(file_size * obs_dim_))
    Fail("an action-free view needs observations ({} x {}), got {} values", obs_dim_, file_size,
         states_.size());
  AFB_CHECK_EQ(rewards_.size(), static_cast<size_t>(file_size));
  AFB_CHECK_EQ(terminals_.size(), static_cast<size_t>(file_size));
  AFB_CHECK_EQ(timeouts_.size(), static_cast<size_t>(file_size));

  // Trajectories by D4RL's rule; keep only the prefix they cover.
  trajectories_ = FindTrajectories(terminals_, timeouts_, rewards_, &size_);
  if (trajectories_.empty())
    Fail("no complete trajectory: none of the {} transitions is a terminal or a timeout",
         file_size);
  dropped_tail_ = file_size - size_;
  states_.resize(size_ * obs_dim_);
  rewards_.resize(size_);
  terminals_.resize(size_);
  timeouts_.resize(size_);
  states_.shrink_to_fit();

  // Returns-to-go: reverse cumulative sum inside each trajectory.
  returns_to_go_.assign(size_, 0.0f);
  for (const Trajectory& t : trajectories_) {
    double sum = 0;
    for (int64_t i = t.start + t.length - 1; i >= t.start; --i) {
      sum += rewards_[i];
      returns_to_go_[i] = static_cast<float>(sum);
    }
  }

  // State statistics over every kept transition (two passes, in double).
  const int D = obs_dim_;
  std::vector<double> mean(D, 0.0), var(D, 0.0);
  for (int64_t i = 0; i < size_; ++i)
    for (int d = 0; d < D; ++d) mean[d] += states_[i * D + d];
  for (int d = 0; d < D; ++d) mean[d] /= static_cast<double>(size_);
  for (int64_t i = 0; i < size_; ++i)
    for (int d = 0; d < D; ++d) {
      const double x = states_[i * D + d] - mean[d];
      var[d] += x * x;
    }
  state_mean_.resize(D);
  state_std_.resize(D);
  for (int d = 0; d < D; ++d) {
    state_mean_[d] = static_cast<float>(mean[d]);
    state_std_[d] = static_cast<float>(std::sqrt(var[d] / static_cast<double>(size_)) + 1e-6);
  }

  // Delta statistics over s[t+1] - s[t] inside trajectories.
  std::vector<double> dmean(D, 0.0), dvar(D, 0.0);
  int64_t count = 0;
  for (const Trajectory& t : trajectories_) {
    for (int64_t i = t.start; i + 1 < t.start + t.length; ++i, ++count)
      for (int d = 0; d < D; ++d)
        dmean[d] += static_cast<double>(states_[(i + 1) * D + d]) - states_[i * D + d];
  }
  delta_mean_.assign(D, 0.0f);
  delta_std_.assign(D, 1.0f);
  if (count > 0) {
    for (int d = 0; d < D; ++d) dmean[d] /= static_cast<double>(count);
    for (const Trajectory& t : trajectories_) {
      for (int64_t i = t.start; i + 1 < t.start + t.length; ++i)
        for (int d = 0; d < D; ++d) {
          const double x =
              static_cast<double>(states_[(i + 1) * D + d]) - states_[i * D + d] - dmean[d];
          dvar[d] += x * x;
        }
    }
    for (int d = 0; d < D; ++d) {
      delta_mean_[d] = static_cast<float>(dmean[d]);
      delta_std_[d] = static_cast<float>(std::sqrt(dvar[d] / static_cast<double>(count)) + 1e-6);
    }
  }

  // Content hash over what the view holds.
  const uint64_t parts[5] = {
      Checksum64(states_.data(), states_.size() * sizeof(float)),
      Checksum64(rewards_.data(), rewards_.size() * sizeof(float)),
      Checksum64(terminals_.data(), terminals_.size()),
      Checksum64(timeouts_.data(), timeouts_.size()),
      static_cast<uint64_t>(obs_dim_),
  };
  content_hash_ = Checksum64(parts, sizeof(parts));
}

ActionFreeView ReadActionFreeView(const std::string& path, int obs_dim) {
  ReadOptions options;
  options.expect_obs_dim = obs_dim;
  options.actions = false;
  options.next_observations = false;
  options.infos = false;
  try {
    return ActionFreeView(ReadDataset(path, options));
  } catch (const Error& e) {
    const std::string what = e.what();
    if (what.rfind(path, 0) == 0) throw;  // already names the file
    Fail("{}: {}", path, what);
  }
}

}  // namespace afb::data
