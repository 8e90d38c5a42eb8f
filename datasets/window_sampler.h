// Training windows for AFDT-style planners, as the reference AFDT training draws them
// (AFG af_guide/utils/afdt.py D4RLTrajectoryDataset + a shuffled DataLoader; facts.md §1.3):
//
//   * one window per trajectory draw, trajectories drawn uniformly: each epoch visits every
//     trajectory once in a fresh seeded order (DataLoader shuffle=True). Batches are always
//     full: an epoch boundary may fall inside a batch (the reference's short last batch is not
//     reproduced; afbench keeps the batch size fixed);
//   * trajectory of length L >= K: start si uniform in [0, L - K], K steps, timesteps
//     si..si+K-1 (absolute within the trajectory), mask all ones;
//   * L < K: the whole trajectory, RIGHT-padded with zeros to K, timesteps 0..K-1,
//     mask 1 on real steps and 0 on padding;
//   * states normalised with the view's state mean/std (padding stays 0 after normalising, as
//     in the reference), returns-to-go divided by rtg_scale.
//
// Plus the reference's train/valid split by trajectories: train = floor(n / 10) * 9.
#pragma once

#include <cstdint>
#include <vector>

#include "core/binary_io.h"
#include "core/rng.h"
#include "datasets/action_free_view.h"

namespace afb::data {

// Preallocated batch buffers, column-major. Allocate once, Sample() many times.
struct WindowBatch {
  int obs_dim = 0;
  int context_len = 0;               // K
  int batch_size = 0;                // B
  std::vector<float> states;         // (obs_dim x K x B) element (d, k, b) at d + D*(k + K*b)
  std::vector<float> returns_to_go;  // (K x B) scaled by 1/rtg_scale
  std::vector<int32_t> timesteps;    // (K x B)
  std::vector<float> mask;           // (K x B) 1 = real step, 0 = padding
  std::vector<int64_t> trajectory;   // (B) trajectory index (into view.trajectories())
  std::vector<int64_t> start;        // (B) window start within that trajectory

  void Allocate(int obs_dim, int context_len, int batch_size);
  const float* state(int k, int b) const {
    return states.data() + static_cast<size_t>(obs_dim) * (k + context_len * b);
  }
};

class WindowSampler {
 public:
  struct Options {
    int context_len = 20;    // K
    double rtg_scale = 1.0;  // returns-to-go are divided by this
    bool normalize_states = true;
  };

  // Samples from the trajectories `trajectory_ids` of `view` (which must outlive the sampler).
  WindowSampler(const ActionFreeView& view, std::vector<int64_t> trajectory_ids,
                const Options& options, uint64_t seed);

  // Fills every column of `batch` (allocated for this view's obs_dim and K).
  void Sample(WindowBatch* batch);

  int64_t epoch() const { return epoch_; }
  const Options& options() const { return options_; }

  // Where the sampler is: this epoch's order, the position in it, the epoch count and the
  // generator, so that a sampler restored by LoadState draws what the saved one would have.
  // LoadState takes the state of a sampler over the same trajectories (afb::Error otherwise).
  void SaveState(BinaryWriter* w) const;
  void LoadState(BinaryReader* r);

 private:
  int64_t NextTrajectory();
  void FillWindow(int64_t trajectory_index, int b, WindowBatch* batch);

  const ActionFreeView* view_;
  std::vector<int64_t> order_;  // this epoch's visiting order
  size_t next_ = 0;
  int64_t epoch_ = 0;
  Options options_;
  Rng rng_;
};

struct TrainValidSplit {
  std::vector<int64_t> train;  // trajectory indices
  std::vector<int64_t> valid;
};

// Seeded random split of trajectories 0..n-1: train = floor(n / 10) * 9, the rest valid
// (the reference uses torch random_split with these sizes, unseeded).
TrainValidSplit SplitTrainValid(int64_t num_trajectories, uint64_t seed);
// The planners' split: SplitTrainValid, except that with under 10 trajectories (one side empty)
// both sides hold all of them.
TrainValidSplit SplitTrainValidOrAll(int64_t num_trajectories, uint64_t seed);

}  // namespace afb::data
