// TtPlanner: AF-Guide[TT]'s planner. Beam search over imagined action-free transitions with the
// AFTT model, batched over N envs, key/value-cached (facts.md Part A; Faster-TT beam_plan, §6).
//
// Per Plan(obs_t), env by env (all envs and all beams as one batch):
//   prefix   the env's last `context_transitions` transitions (state bins, real reward bin, the
//            value bin sampled when it was planned) and s_t, fed as one batch of columns through
//            the same incremental forward as the beams; then r_t and V_t are sampled
//            (top-k_reward) and fed, so the prefix ends on a complete transition;
//   step h = 1..H: every beam is expanded `expansion` times; each candidate samples the D
//            tokens of s_{t+h} dimension by dimension (top-k_state, temperature), then r_{t+h}
//            and V_{t+h} (top-k_reward); its score is
//              sum_{j <= h} gamma^(j-1) E[r_{t+j}] + gamma^h E[V_{t+h}]
//            (expectations over bin centres of the full softmax, as Faster-TT); the best
//            `beam_width` candidates are kept;
//   goal     s~(t+1) = the first planned state of the best beam, decoded from bin centres
//            (with replan_every k > 1, the next k - 1 goals are that plan's next states).
// Reward and value of the step being planned from are shared by all beams, so they do not
// change the ranking. The model's window must hold the prefix and the plan:
// context_transitions + horizon + 1 <= context_len.
//
// Key/value cache: the prefix keys/values are computed once per env and shared by its beams;
// each candidate stores only the keys/values of its own D + 1 tokens (value tokens are never
// attended to, so theirs are not kept), and reaches its ancestors' tokens through a table of
// candidate indices per step, so selecting beams copies no keys. Candidates (even one env's) are
// split into contiguous column ranges that threads take in turn; every column's arithmetic is the
// same in any range, and sampling draws come from a counter-based stream per (env, plan, step,
// candidate, token), so plans do not depend on the thread count or the ranges.
#pragma once

#include <memory>
#include <span>
#include <vector>

#include "algos/nn/packed_matrix.h"
#include "algos/nn/task_team.h"
#include "algos/planners/aftt_model.h"
#include "algos/planners/planner.h"
#include "algos/planners/tt_search.h"

namespace afb::planners {

// The planner's options: the search a run sets (tt_search.h: beam, expansion, horizon,
// context, replan every, top-k of the state tokens, weight format), and what stays fixed.
struct TtPlannerOptions {
  TtSearch search;
  int top_k_reward = 1;
  double temperature = 1.0;
  double discount = 0.99;
  uint64_t seed = 0;
  int threads = 1;  // threads running the groups
  // Column groups (contiguous ranges of envs for the prefix and of candidates for the beams)
  // that threads take in turn; 0: one per 64 candidates, at least one per thread. Plans are
  // the same for any grouping.
  int groups = 0;
};

class TtPlanner : public Planner {
 public:
  // state_std: the dataset's state std (+1e-6), the guiding reward's scale.
  TtPlanner(std::shared_ptr<const TtNet<float>> net, Discretizer disc, std::vector<float> state_std,
            const TtPlannerOptions& options = {});
  ~TtPlanner() override;

  int obs_dim() const override { return D_; }
  int num_envs() const override { return N_; }
  std::string kind() const override { return "tt"; }
  std::span<const float> state_std() const override { return state_std_; }

  void Allocate(int num_envs) override;
  void Reset(std::span<const uint8_t> env_mask) override;
  void Plan(const float* obs, float* goal) override;
  void Observe(const float* obs_next, const float* reward) override;
  void SaveState(BinaryWriter& w) const override;
  void LoadState(BinaryReader& r) override;

  // --- the last Plan, for tests and diagnostics ---
  // Env e's prefix tokens (including the sampled r_t and V_t) and its last search's best plan
  // (H*M tokens), as of that search.
  std::vector<int32_t> LastPrefix(int e) const;
  std::vector<int32_t> LastBestPlan(int e) const;
  double LastBestScore(int e) const { return beam_score_[size_t(e) * B_]; }
  const TtPlannerOptions& options() const { return options_; }
  const Discretizer& discretizer() const { return disc_; }

 private:
  struct Col;
  struct Group;
  static Col PrefixCol(int env, int pos, int type);  // a column writing prefix slot pos
  void PrefixGroup(Group* g);
  void StepGroup(Group* g, int h);
  void Select(int e, int h);
  // Runs g->cols[0..n) with tokens g->tok through the network; logits of the token after each
  // of the last n_head columns (all of one token type) into g->logits (V x n_head).
  void Feed(Group* g, int n, int n_head);
  int32_t Sample(const float* logits, int top_k, uint64_t key, int e) const;
  double Expect(const float* logits, int dim) const;
  uint64_t DrawKey(int e, int h, int c, int k) const;

  std::shared_ptr<const TtNet<float>> net_;
  // the products' weights in options.search.weights, per layer and per head (token type)
  struct LayerWeights {
    nn::PackedMatrix qkv, proj, fc, fc2;  // (3C x C) query, key, value stacked; (C x C), ...
  };
  std::vector<LayerWeights> w_;           // L
  std::vector<nn::PackedMatrix> head_w_;  // M of (V x C)
  Discretizer disc_;
  std::vector<float> state_std_;
  TtPlannerOptions options_;
  int D_ = 0, M_ = 0, V_ = 0, C_ = 0, L_ = 0, N_ = 0;
  int B_ = 0, E_ = 0, BE_ = 0, H_ = 0, CX_ = 0, PM_ = 0, KC_ = 0;  // PM: prefix max, KC: D + 1
  int PS_ = 0;  // key/value slots per env's prefix: PM rounded up to 16

  // --- per env context ---
  std::vector<int32_t> n_past_;       // (N) transitions in the history
  std::vector<int32_t> hist_;         // (M x CX*N) oldest first
  std::vector<int32_t> cur_state_;    // (D x N) s_t's bins (set by Plan)
  std::vector<int32_t> cur_value_;    // (N) V_t's sampled bin
  std::vector<uint8_t> planned_;      // (N)
  std::vector<uint64_t> plan_count_;  // (N) plans so far (sampling counter)
  std::vector<int32_t> plan_age_;     // (N) goals served from the last search
  std::vector<uint8_t> replan_;       // (N) this Plan searches
  std::vector<int32_t> best_plan_;    // (H*M x N) the last search's best plan
  // --- prefix, per env ---
  std::vector<int32_t> pre_tok_;  // (PM x N)
  std::vector<int32_t> pre_len_;  // (N) tokens incl. r_t and V_t
  // keys are stored transposed (a key is a row), so a query's scores over a run of keys are
  // sums of contiguous columns; values as columns, so the output sums contiguous columns
  std::vector<nn::Mat<float>> pre_k_, pre_v_;  // L of (PS*N x C), (C x PS*N)
  Eigen::VectorXf key_bias_, key_vis_;         // (PM) 0 / -1e30 and 1 / 0 (value positions)
  nn::Mat<float> env_logits_;                  // (V x N) first state token after the prefix
  // --- candidates (global index e*BE + c) and beams (e*B + b) ---
  // [level][layer] keys (KC x C*N*BE: candidate c's key slot i, dimension d at row i, column
  // c*C + d, so one head's keys of a candidate are contiguous), values (C x KC*N*BE)
  std::vector<std::vector<nn::Mat<float>>> chk_k_, chk_v_;
  nn::Mat<float> cand_logits_;                 // (V x N*BE)
  std::vector<int32_t> cand_tok_;              // (M x N*BE)
  std::vector<double> cand_ret_, cand_score_;  // (N*BE)
  nn::Mat<float> beam_logits_[2];              // (V x N*B)
  std::vector<int32_t> beam_tok_[2];           // (H*M x N*B)
  std::vector<int32_t> anc_[2];                // (H x N*B) candidate per level
  std::vector<double> beam_ret_[2];            // (N*B)
  std::vector<double> beam_score_;             // (N*B)
  std::vector<int32_t> order_;                 // (BE) selection workspace
  int cur_ = 0;                                // current beam buffer

  std::vector<std::unique_ptr<Group>> groups_;
  std::unique_ptr<nn::TaskTeam> team_;
};

}  // namespace afb::planners
