// AfdtNet: the Action-Free Decision Transformer (facts.md §1.4) and its AF-Imitation variant.
//
// AFDT: tokens (s_k, R_k) per step k, so a window of S steps is T = 2S tokens
//   s_0, R_0, s_1, R_1, ...; state and RTG linear embeddings plus a timestep embedding (added to
//   both tokens of a step), one LayerNorm over the stacked tokens, post-LN GPT blocks, and the
//   next-state change read from the RTG token of each step through one linear head.
// AF-Imitation (use_rtg = false): the same without RTG tokens (T = S), read from the state token.
//
// Tokens are columns: sequence b, token t is column b*T + t. Parameter names follow the
// reference (embed_timestep, embed_state, embed_rtg, embed_ln, transformer.<i>.*, predict_state).
#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <string>
#include <vector>

#include "algos/nn/attention.h"
#include "algos/nn/layers.h"
#include "algos/nn/losses.h"
#include "algos/nn/param_store.h"
#include "core/rng.h"

namespace afb::planners {

struct AfdtConfig {
  int state_dim = 0;
  int hidden = 128;         // C
  int blocks = 3;           // 1 for maze2d
  int heads = 1;            // NH
  double dropout = 0.1;     // attention, residual and MLP dropout
  int context_len = 20;     // K steps
  int max_timestep = 4096;  // timestep table size
  bool use_rtg = true;      // false: AF-Imitation (states only)

  int tokens_per_step() const { return use_rtg ? 2 : 1; }
  // Architecture string stored in parameter files and hashed into cache keys.
  std::string Describe() const {
    return fmt::format("afdt d={} C={} L={} NH={} p={} K={} ts={} rtg={}", state_dim, hidden,
                       blocks, heads, dropout, context_len, max_timestep, use_rtg ? 1 : 0);
  }
  void Validate() const {
    AFB_CHECK(state_dim > 0, "AfdtConfig: state_dim {} must be positive", state_dim);
    AFB_CHECK(hidden > 0 && heads > 0 && hidden % heads == 0,
              "AfdtConfig: hidden {} not divisible by heads {}", hidden, heads);
    AFB_CHECK(blocks >= 1 && context_len >= 1 && max_timestep >= 1,
              "AfdtConfig: blocks {}, context_len {}, max_timestep {} must be >= 1", blocks,
              context_len, max_timestep);
  }
};

// Activations of one forward over B sequences of S steps (T = tokens_per_step * S tokens).
template <typename T>
struct AfdtCache {
  int B = 0, S = 0, TT = 0;
  nn::Mat<T> es, er, et;     // (C x B*S) state, rtg, timestep embeddings
  nn::Mat<T> h0;             // (C x B*T) stacked tokens before embed_ln
  nn::LayerNormCache<T> ln;  //
  // blocks + 1: embed_ln out, block outs, (C x B*T) each but the last block's, which is
  // (C x B*S): that block outputs only the head tokens (the RTG tokens, or every state token
  // without them), the only ones the loss reads
  std::vector<nn::Mat<T>> x;
  std::vector<nn::GptBlockCache<T>> blk;
  nn::Mat<T> pred;  // (D x B*S) predicted normalised state change
  // backward workspace
  std::vector<nn::Mat<T>> dx;  // shaped as x
  nn::Mat<T> dh0;              // (C x B*T)
  nn::Mat<T> des, der, det;    // (C x B*S)
};

template <typename T>
class AfdtNet {
 public:
  explicit AfdtNet(const AfdtConfig& c) : c_(c) {
    c.Validate();
    const int C = c.hidden;
    embed_timestep_ = nn::Embedding<T>(&ps_, "embed_timestep", c.max_timestep, C);
    if (c.use_rtg) embed_rtg_ = nn::Linear<T>(&ps_, "embed_rtg", 1, C);
    embed_state_ = nn::Linear<T>(&ps_, "embed_state", c.state_dim, C);
    embed_ln_ = nn::LayerNorm<T>(&ps_, "embed_ln", C);
    for (int l = 0; l < c.blocks; ++l)
      blocks_.emplace_back(&ps_, fmt::format("transformer.{}", l), C, c.heads, c.dropout);
    predict_state_ = nn::Linear<T>(&ps_, "predict_state", C, c.state_dim);
    ps_.Allocate();
  }

  // PyTorch default inits, in the reference's construction order.
  void Init(uint64_t seed) {
    Rng rng(seed);
    embed_timestep_.Init(&ps_, rng);
    if (c_.use_rtg) embed_rtg_.Init(&ps_, rng);
    embed_state_.Init(&ps_, rng);
    embed_ln_.Init(&ps_);
    for (const auto& b : blocks_) b.Init(&ps_, rng);
    predict_state_.Init(&ps_, rng);
  }

  const AfdtConfig& config() const { return c_; }
  nn::ParamStore<T>& params() { return ps_; }
  const nn::ParamStore<T>& params() const { return ps_; }

  void AllocateCache(AfdtCache<T>* c, int B, int S) const {
    const int C = c_.hidden, D = c_.state_dim, TT = c_.tokens_per_step() * S;
    c->B = B;
    c->S = S;
    c->TT = TT;
    for (nn::Mat<T>* m : {&c->es, &c->er, &c->et, &c->des, &c->der, &c->det}) m->resize(C, B * S);
    c->h0.resize(C, B * TT);
    c->dh0.resize(C, B * TT);
    c->ln.Allocate(C, B * TT);
    c->x.assign(c_.blocks + 1, nn::Mat<T>(C, B * TT));
    c->x[c_.blocks].resize(C, B * S);
    c->dx = c->x;
    c->blk.resize(c_.blocks);
    for (int l = 0; l < c_.blocks; ++l)
      blocks_[l].AllocateCache(&c->blk[l], B, TT,
                               l + 1 == c_.blocks ? HeadTokens() : nn::QueryLayout{});
    c->pred.resize(D, B * S);
  }

  // states (D x B*S) normalised, rtg (1 x B*S) scaled (ignored without RTG tokens),
  // timesteps (B*S), column b*S + k = step k of sequence b  ->  c->pred (D x B*S)
  void Forward(const nn::ParamStore<T>& ps, nn::CMatRef<T> states, nn::CMatRef<T> rtg,
               const int32_t* timesteps, bool training, Rng& rng, AfdtCache<T>* c) const {
    const int B = c->B, S = c->S, TT = c->TT, tps = c_.tokens_per_step();
    // token embeddings, timestep embedding added to each token of its step
    embed_state_.Forward(ps, states, c->es);
    embed_timestep_.Forward(ps, timesteps, c->et);
    if (c_.use_rtg) embed_rtg_.Forward(ps, rtg, c->er);
    for (int b = 0; b < B; ++b)
      for (int k = 0; k < S; ++k) {
        const int n = b * S + k, t = b * TT + tps * k;
        c->h0.col(t) = c->es.col(n) + c->et.col(n);
        if (c_.use_rtg) c->h0.col(t + 1) = c->er.col(n) + c->et.col(n);
      }
    // embed_ln, then the blocks
    embed_ln_.Forward(ps, c->h0, &c->ln, c->x[0]);
    for (int l = 0; l < c_.blocks; ++l)
      blocks_[l].Forward(ps, c->x[l], training, rng, &c->blk[l], c->x[l + 1]);
    // predict_state from the last token of every step (R_k, or s_k without RTG tokens): the
    // last block's outputs, column b*S + k
    predict_state_.Forward(ps, c->x[c_.blocks], c->pred);
  }

  // dpred (D x B*S) -> grads += dL/dparams (after Forward on the same inputs and cache)
  void Backward(const nn::ParamStore<T>& ps, nn::CMatRef<T> states, nn::CMatRef<T> rtg,
                const int32_t* timesteps, nn::CMatRef<T> dpred, AfdtCache<T>* c,
                nn::ParamStore<T>* grads) const {
    const int B = c->B, S = c->S, TT = c->TT, tps = c_.tokens_per_step(), L = c_.blocks;
    // head (its input gradient is the last block's output gradient), blocks in reverse, then
    // embed_ln
    predict_state_.Backward(ps, c->x[L], dpred, c->dx[L], grads, false, /*overwrite_dx=*/true);
    for (int l = L - 1; l >= 0; --l) {
      c->dx[l].setZero();
      blocks_[l].Backward(ps, c->x[l], &c->blk[l], c->dx[l + 1], c->dx[l], grads);
    }
    embed_ln_.Backward(ps, &c->ln, c->dx[0], c->dh0, grads, /*overwrite_dx=*/true);
    // split token gradients into the embeddings
    for (int b = 0; b < B; ++b)
      for (int k = 0; k < S; ++k) {
        const int n = b * S + k, t = b * TT + tps * k;
        c->des.col(n) = c->dh0.col(t);
        c->det.col(n) = c->dh0.col(t);
        if (c_.use_rtg) {
          c->der.col(n) = c->dh0.col(t + 1);
          c->det.col(n) += c->dh0.col(t + 1);
        }
      }
    embed_state_.Backward(ps, states, c->des, nn::NoInputGrad<T>(), grads);
    if (c_.use_rtg) embed_rtg_.Backward(ps, rtg, c->der, nn::NoInputGrad<T>(), grads);
    embed_timestep_.Backward(timesteps, c->det, grads);
  }

  // Multiply-adds of one forward over B*S steps (for GFLOP/s: training ~ 3x this). The last
  // block computes keys and values for all T tokens but the rest only for the S head tokens.
  int64_t ForwardMacs(int B, int S) const {
    const int64_t C = c_.hidden, TT = int64_t{c_.tokens_per_step()} * S, D = c_.state_dim;
    const int64_t per_block = B * TT * 12 * C * C + 2 * B * TT * TT * C;  // linear + attention
    const int64_t last = B * TT * 2 * C * C + int64_t{B} * S * 10 * C * C + 2 * B * TT * S * C;
    return (c_.blocks - 1) * per_block + last + int64_t{B} * S * (2 * D * C + C);
  }

  // The tokens the last block outputs: the RTG token of each step (odd positions), or every
  // state token without RTG tokens.
  nn::QueryLayout HeadTokens() const {
    return {.stride = c_.tokens_per_step(), .offset = c_.tokens_per_step() - 1};
  }

  // --- layers, for the incremental planner ---
  const nn::Embedding<T>& embed_timestep() const { return embed_timestep_; }
  const nn::Linear<T>& embed_rtg() const { return embed_rtg_; }
  const nn::Linear<T>& embed_state() const { return embed_state_; }
  const nn::LayerNorm<T>& embed_ln() const { return embed_ln_; }
  const std::vector<nn::GptBlock<T>>& blocks() const { return blocks_; }
  const nn::Linear<T>& predict_state() const { return predict_state_; }

 private:
  AfdtConfig c_;
  nn::ParamStore<T> ps_;
  nn::Embedding<T> embed_timestep_;
  nn::Linear<T> embed_rtg_, embed_state_;
  nn::LayerNorm<T> embed_ln_;
  std::vector<nn::GptBlock<T>> blocks_;
  nn::Linear<T> predict_state_;
};

// ---------------------------------------------------------------------------------------------
// Loss: L1 on the normalised next-state change (Part A's consistent transform):
//   target_k = (s_{k+1} - s_k - delta_mean) / delta_std   in raw units,
// valid where step k and step k+1 are both real. The last step of a window has no target.

// states (D x B*S) NORMALISED (as WindowBatch holds them), mask (B*S) of 0/1
//   -> target (D x B*S), valid (1 x B*S)
template <typename T>
void DeltaTargets(int D, int B, int S, const float* states, const float* mask,
                  const float* state_std, const float* delta_mean, const float* delta_std,
                  nn::MatRef<T> target, nn::MatRef<T> valid) {
  for (int b = 0; b < B; ++b)
    for (int k = 0; k < S; ++k) {
      const int n = b * S + k;
      const bool ok = k + 1 < S && mask[n] != 0.f && mask[n + 1] != 0.f;
      valid(0, n) = ok ? T(1) : T(0);
      for (int d = 0; d < D; ++d) {
        if (!ok) {
          target(d, n) = T(0);
          continue;
        }
        const double raw = (double(states[(n + 1) * D + d]) - states[n * D + d]) * state_std[d];
        target(d, n) = T((raw - delta_mean[d]) / delta_std[d]);
      }
    }
}

}  // namespace afb::planners
