// AfdtPlanner: AFDT / AF-Imitation queried online as the reference does (facts.md §1.7), batched
// over N envs, with key/value-cached incremental inference.
//
// At step t env e's window holds steps begin..t, begin = max(0, t + 1 - K), tokens
// (s_begin, R_begin, ..., s_t, R_t) with no padding; the prediction is read at the last token;
// goal = obs_t + pred * delta_std + delta_mean (Part A: the exact inverse of the training target).
//
// Incremental inference (exact, the same numbers as recomputing the window):
//   * block 0's queries, keys and values depend only on their own token, so they are cached
//     per token and a step computes them for the new tokens only;
//   * while the window grows (t < K), every block's keys/values stay valid: a step runs only
//     the new tokens through every block;
//   * once the window slides, blocks >= 1 see a different context for every token, so their
//     keys/values are recomputed over the window (with one block, as for maze2d, nothing is;
//     options.sliding_cache trades this exactness for speed);
//   * the last block computes its output for the last token only.
// Envs are split into a fixed number of contiguous groups (options.env_groups), each with its own
// workspace, run by options.threads threads: results are bitwise the same for any thread count.
#pragma once

#include <limits>
#include <memory>
#include <span>
#include <vector>

#include "algos/nn/task_team.h"
#include "algos/planners/afdt_model.h"
#include "algos/planners/planner.h"

namespace afb::planners {

// What a planner needs besides weights: dataset statistics and the task's RTG settings.
struct PlannerStats {
  std::vector<float> state_mean, state_std;  // (obs_dim)
  std::vector<float> delta_mean, delta_std;  // (obs_dim)
  double rtg_target = 0;                     // unscaled return-to-go at episode start
  double rtg_scale = 1;
};

struct AfdtPlannerOptions {
  bool incremental = true;  // false: recompute the whole window every step (the reference)
  // The unscaled return-to-go an episode starts from (NaN: the planner file's, which is the
  // task's, facts.md §1.3). AF-Imitation has no return input and ignores it.
  double rtg_target = std::numeric_limits<double>::quiet_NaN();
  // Approximate, off by default: once the window slides, keep every block's cached keys/values
  // (each computed with the context it had when its token arrived) instead of recomputing
  // blocks >= 1 over the window. Costs two tokens per step at any depth, but differs from the
  // reference (which re-reads the window from scratch) for more than one block.
  bool sliding_cache = false;
  // Envs are split into min(env_groups, N) contiguous groups, each planned as one batch (its
  // own GEMMs); `threads` threads run the groups. The split does not depend on `threads`, so
  // neither do the results (a GEMM's summation order can depend on its column count: Eigen
  // even switches to a matrix-vector kernel for one column). Threads beyond env_groups x
  // token_parts idle.
  int env_groups = 2;
  // Within a group, each block's token columns are cut into token_parts contiguous parts that
  // threads also share. Fixed like env_groups, so results do not depend on `threads`; 0 = 2
  // when there is a single group (N = 1), else 1. Measured (planner_bench, 3 blocks, N = 1,
  // full window): 2 parts take 228 us on 2 threads against 322 us unsplit, and 339 us on one
  // thread (smaller GEMMs). The online loop keeps 1: its planner overlaps the agent's work,
  // and a second planner thread there competed with the learner's threads (AF-Guide fell
  // from 803 to 599 env steps/s on halfcheetah).
  int token_parts = 1;
  int threads = 1;
};

class AfdtPlanner : public Planner {
 public:
  // Takes the network (weights are not copied again) and the statistics.
  AfdtPlanner(std::shared_ptr<const AfdtNet<float>> net, PlannerStats stats,
              const AfdtPlannerOptions& options = {});
  ~AfdtPlanner() override;

  int obs_dim() const override { return net_->config().state_dim; }
  int num_envs() const override { return num_envs_; }
  std::string kind() const override { return net_->config().use_rtg ? "afdt" : "imi"; }
  std::span<const float> state_std() const override { return stats_.state_std; }

  void Allocate(int num_envs) override;
  void Reset(std::span<const uint8_t> env_mask) override;
  void Plan(const float* obs, float* goal) override;
  void Observe(const float* obs_next, const float* reward) override;
  void SaveState(BinaryWriter& w) const override;
  void LoadState(BinaryReader& r) override;

  // Normalised predicted state change of the last Plan (obs_dim x N), for tests.
  const nn::Mat<float>& last_prediction() const { return pred_; }
  const AfdtNet<float>& net() const { return *net_; }
  const PlannerStats& stats() const { return stats_; }

 private:
  struct Group;  // per-thread workspace over a contiguous range of envs
  // Incremental planning in stages: Prepare (per group: window bookkeeping, the new tokens'
  // embeddings and block-0 caches, column layouts), then per block BlockKeys (this block's
  // keys/values and queries) and BlockRest (attention and the rest of the block), each for one
  // part of a group's columns.
  void PlanIncremental(const float* obs);
  void Prepare(Group* g, const float* obs);
  void BlockKeys(Group* g, int l, int part);
  void BlockRest(Group* g, int l, int part);
  void PlanGroupFull(Group* g, const float* obs);

  std::shared_ptr<const AfdtNet<float>> net_;
  PlannerStats stats_;
  AfdtPlannerOptions options_;
  int num_envs_ = 0;
  int TK_ = 0;     // tokens in a full window
  int parts_ = 1;  // token parts per group (Allocate)

  // --- per env context ---
  std::vector<int64_t> step_;     // (N) steps committed this episode (t of the next Plan)
  std::vector<int64_t> start_;    // (N) first step of the cached window
  std::vector<double> rtg_;       // (N) running return-to-go (scaled)
  std::vector<uint8_t> planned_;  // (N) Plan ran since the last Observe
  nn::Mat<float> hist_s_;         // (D x K*N) normalised states of the window, step-ordered
  nn::Mat<float> hist_r_;         // (1 x K*N) RTGs of the window
  std::vector<int32_t> hist_t_;   // (K*N) timesteps of the window
  // --- key/value cache, env e at columns [e*TK, e*TK + window tokens) ---
  nn::Mat<float> x0_;              // (C x TK*N) block-0 inputs (embed_ln outputs)
  nn::Mat<float> q0_;              // (C x TK*N) block-0 queries
  std::vector<nn::Mat<float>> k_;  // blocks of (C x TK*N)
  std::vector<nn::Mat<float>> v_;  // blocks of (C x TK*N)
  nn::Mat<float> pred_;            // (D x N)

  std::vector<std::unique_ptr<Group>> groups_;
  std::unique_ptr<nn::TaskTeam> team_;
};

}  // namespace afb::planners
