// AFTT: the action-free Trajectory Transformer of AF-Guide[TT] (facts.md Part A, §1.10, §6).
//
// A transition is M = D + 2 tokens: the D state dimensions, the reward and the value (discounted
// sum of the FUTURE rewards, gamma 0.99), each discretised into V uniform bins fitted on the
// dataset (Discretizer). Token p of a window has type p % M and enters through one embedding
// table with a block of V rows per type (TT's offset tokens), plus a learned position embedding.
//
// GPT as the TT reference (jannerm/trajectory-transformer models/transformers.py): PRE-LayerNorm
// blocks x = x + Attn(LN1(x)); x = x + MLP(LN2(x)), a final LayerNorm, and separate bias-free
// output heads per token type (head m reads position p with p % M == m and predicts token p + 1).
// Attention is causal and, as in TT, no query may attend to a VALUE token (those carry future
// information). Faster-TT's block differs (its residual stream restarts from LN1(x)); afbench
// follows TT's standard pre-LN form. Inits: N(0, 0.02) for linear, embedding and position
// weights, zero biases, LayerNorm 1/0 (TT _init_weights).
//
// Tokens are columns: sequence b, position t is column b*T + t.
#pragma once

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <unsupported/Eigen/SpecialFunctions>
#include <vector>

#include "algos/nn/gemm.h"
#include "algos/nn/layers.h"
#include "algos/nn/losses.h"
#include "algos/nn/param_store.h"
#include "core/error.h"
#include "core/rng.h"

namespace afb::planners {

struct TtConfig {
  int state_dim = 0;     // D
  int bins = 100;        // V, per dimension
  int hidden = 128;      // C
  int layers = 4;        // L
  int heads = 4;         // NH
  double dropout = 0.1;  // embedding, attention, residual and MLP dropout
  int context_len = 10;  // transitions per training window (the position table covers them)

  int transition_dim() const { return state_dim + 2; }            // M
  int seq_len() const { return context_len * transition_dim(); }  // position table size
  std::string Describe() const {
    return fmt::format("aftt d={} V={} C={} L={} NH={} p={} K={}", state_dim, bins, hidden, layers,
                       heads, dropout, context_len);
  }
  void Validate() const {
    AFB_CHECK(state_dim > 0, "TtConfig: state_dim {} must be positive", state_dim);
    AFB_CHECK(bins >= 2, "TtConfig: bins {} must be >= 2", bins);
    AFB_CHECK(hidden > 0 && heads > 0 && hidden % heads == 0,
              "TtConfig: hidden {} not divisible by heads {}", hidden, heads);
    AFB_CHECK(layers >= 1 && context_len >= 2,
              "TtConfig: layers {} must be >= 1, context_len {} >= 2", layers, context_len);
    AFB_CHECK(dropout >= 0 && dropout < 1, "TtConfig: dropout {} not in [0, 1)", dropout);
  }
};

// ---------------------------------------------------------------------------------------------
// Per-dimension uniform bins (Faster-TT KBinsDiscretizer, strategy "uniform"): edges
// linspace(lo, hi, V + 1), bin = floor((x - lo) / width) clamped to [0, V - 1] (values outside
// the fitted range clamp), decode = bin centre. A constant dimension has width 0: bin 0, centre lo.
class Discretizer {
 public:
  Discretizer() = default;
  Discretizer(std::vector<float> lo, std::vector<float> hi, int bins)
      : lo_(std::move(lo)), hi_(std::move(hi)), bins_(bins) {
    AFB_CHECK(bins >= 2, "Discretizer: {} bins", bins);
    AFB_CHECK(lo_.size() == hi_.size() && !lo_.empty(), "Discretizer: {} lows, {} highs",
              lo_.size(), hi_.size());
    for (size_t d = 0; d < lo_.size(); ++d) {
      AFB_CHECK(std::isfinite(lo_[d]) && std::isfinite(hi_[d]) && lo_[d] <= hi_[d],
                "Discretizer: dimension {} has range [{}, {}]", d, lo_[d], hi_[d]);
      width_.push_back((double(hi_[d]) - lo_[d]) / bins);
    }
  }
  // Fits per-dimension min/max over n points of `dims` values (x (dims x n), column-major).
  static Discretizer Fit(const float* x, int dims, int64_t n, int bins) {
    AFB_CHECK(n > 0 && dims > 0, "Discretizer::Fit on {} points of {} dims", n, dims);
    std::vector<float> lo(dims, std::numeric_limits<float>::infinity());
    std::vector<float> hi(dims, -std::numeric_limits<float>::infinity());
    for (int64_t i = 0; i < n; ++i)
      for (int d = 0; d < dims; ++d) {
        const float v = x[i * dims + d];
        AFB_CHECK(std::isfinite(v), "Discretizer::Fit: value {} at point {}, dimension {}", v, i,
                  d);
        lo[d] = std::min(lo[d], v);
        hi[d] = std::max(hi[d], v);
      }
    return Discretizer(std::move(lo), std::move(hi), bins);
  }

  int32_t Encode(int d, double x) const {
    if (width_[d] <= 0) return 0;
    const double b = std::floor((x - lo_[d]) / width_[d]);
    return int32_t(std::clamp(b, 0.0, double(bins_ - 1)));
  }
  float Centre(int d, int32_t bin) const { return float(lo_[d] + (bin + 0.5) * width_[d]); }
  double width(int d) const { return width_[d]; }
  int dims() const { return int(lo_.size()); }
  int bins() const { return bins_; }
  const std::vector<float>& lo() const { return lo_; }
  const std::vector<float>& hi() const { return hi_; }

 private:
  std::vector<float> lo_, hi_;
  std::vector<double> width_;
  int bins_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Activations of one forward over B sequences of T tokens.
template <typename T>
struct TtBlockCache {
  nn::LayerNormCache<T> ln1, ln2;
  nn::Mat<T> h1, q, k, v, yh, a, amask, x1, h2, fz, fh, m, mmask;  // (C|4C x BT)
  // (T x T*B*NH) attention probabilities. Their dropped-out copy Pd is not kept: the backward
  // draws each (sequence, head)'s mask again from the generator state it started from (so the
  // batch's attention costs one matrix of memory traffic, not two)
  nn::Mat<T> att;
  std::vector<Rng> att_rng;  // (B*NH) the generator before each (sequence, head)'s mask draw
  // backward workspace
  nn::Mat<T> dx1, dm, dfh, dh2, da, dyh, dq, dk, dv, dh1;
  nn::Mat<T> dp, ds;  // (T x T)
};

template <typename T>
struct TtCache {
  int B = 0, TT = 0;
  bool training = false;
  std::vector<int32_t> ids;  // (B*T) embedding rows (type * V + token)
  nn::Mat<T> bias, vis;      // (T x T) attention mask: 0 / -1e30 and 1 / 0 (key j, query i)
  Eigen::Matrix<T, 1, Eigen::Dynamic> colmax;  // (1 x T) softmax workspace
  nn::Mat<T> att_mask;                         // (T x T) one (sequence, head)'s dropout mask
  nn::Mat<T> att_drop;                         // (T x T) its dropped-out probabilities
  nn::Mat<T> e, emask;        // (C x BT) token + position embedding, its dropout mask
  std::vector<nn::Mat<T>> x;  // L + 1 of (C x BT): block inputs, last block's output
  std::vector<TtBlockCache<T>> blk;
  nn::LayerNormCache<T> lnf;
  nn::Mat<T> z;                        // (C x BT) final LayerNorm output
  std::vector<std::vector<int>> cols;  // per token type m: the columns with t % M == m
  std::vector<nn::Mat<T>> zg, lg;      // per type: gathered z (C x n_m), logits (V x n_m)
  nn::Mat<T> logits;                   // (V x BT)
  // backward workspace
  std::vector<nn::Mat<T>> dx;  // L + 1 of (C x BT)
  nn::Mat<T> dz, dzg, dlg;     // (C x BT), per-type scratch
};

template <typename T>
class TtNet {
 public:
  // Attention works on blocks of this many queries, each over the keys up to its end.
  static constexpr int kQueryBlock = 64;

  explicit TtNet(const TtConfig& c) : c_(c) {
    c.Validate();
    const int C = c.hidden, M = c.transition_dim(), V = c.bins;
    tok_emb_ = nn::Embedding<T>(&ps_, "tok_emb", V * M, C);
    pos_emb_ = ps_.Add("pos_emb", C, c.seq_len());
    for (int l = 0; l < c.layers; ++l) {
      Block b;
      const std::string p = fmt::format("blocks.{}", l);
      b.ln1 = nn::LayerNorm<T>(&ps_, p + ".ln1", C);
      b.q = nn::Linear<T>(&ps_, p + ".attn.query", C, C);
      b.k = nn::Linear<T>(&ps_, p + ".attn.key", C, C);
      b.v = nn::Linear<T>(&ps_, p + ".attn.value", C, C);
      b.proj = nn::Linear<T>(&ps_, p + ".attn.proj", C, C);
      b.ln2 = nn::LayerNorm<T>(&ps_, p + ".ln2", C);
      b.fc = nn::Linear<T>(&ps_, p + ".mlp.0", C, 4 * C);
      b.fc2 = nn::Linear<T>(&ps_, p + ".mlp.2", 4 * C, C);
      blocks_.push_back(b);
    }
    ln_f_ = nn::LayerNorm<T>(&ps_, "ln_f", C);
    for (int m = 0; m < M; ++m)
      heads_.emplace_back(&ps_, fmt::format("head.{}", m), C, V, /*bias=*/false);
    ps_.Allocate();
  }

  // TT's init: N(0, 0.02) weights and position table, zero biases, LayerNorm 1/0.
  void Init(uint64_t seed) {
    Rng rng(seed);
    auto normal = [&](const nn::ParamSlice& s) {
      auto w = ps_.Param(s);
      for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = T(0.02 * rng.Normal());
    };
    normal(tok_emb_.weight());
    normal(pos_emb_);
    auto linear = [&](const nn::Linear<T>& l) {
      normal(l.weight());
      if (l.bias().size()) ps_.Param(l.bias()).setZero();
    };
    for (const Block& b : blocks_) {
      b.ln1.Init(&ps_);
      b.ln2.Init(&ps_);
      for (const auto* l : {&b.q, &b.k, &b.v, &b.proj, &b.fc, &b.fc2}) linear(*l);
    }
    ln_f_.Init(&ps_);
    for (const auto& h : heads_) linear(h);
  }

  const TtConfig& config() const { return c_; }
  nn::ParamStore<T>& params() { return ps_; }
  const nn::ParamStore<T>& params() const { return ps_; }

  // Whether parameter `name` gets weight decay (TT's groups: Linear weights only; biases,
  // LayerNorms, the token embedding and the position table are not decayed).
  static bool Decayed(const std::string& name) {
    if (name == "pos_emb" || name == "tok_emb.weight") return false;
    if (name.find(".ln") != std::string::npos || name.rfind("ln_f", 0) == 0) return false;
    return name.size() > 7 && name.compare(name.size() - 7, 7, ".weight") == 0;
  }

  void AllocateCache(TtCache<T>* c, int B, int TT) const {
    AFB_CHECK(TT >= 1 && TT <= c_.seq_len(), "TtNet: {} tokens, the position table has {}", TT,
              c_.seq_len());
    const int C = c_.hidden, V = c_.bins, M = c_.transition_dim(), BT = B * TT;
    const int NH = c_.heads;
    c->B = B;
    c->TT = TT;
    c->ids.assign(BT, 0);
    c->bias.resize(TT, TT);
    c->vis.resize(TT, TT);
    c->colmax.resize(TT);
    c->att_mask.resize(TT, TT);
    c->att_drop.resize(TT, TT);
    for (int i = 0; i < TT; ++i)
      for (int j = 0; j < TT; ++j) {
        const bool on = j <= i && KeyVisible(j, M);
        c->vis(j, i) = on ? T(1) : T(0);
        c->bias(j, i) = on ? T(0) : T(-1e30);
      }
    c->e.resize(C, BT);
    c->emask.resize(C, BT);
    c->x.assign(c_.layers + 1, nn::Mat<T>(C, BT));
    c->dx.assign(c_.layers + 1, nn::Mat<T>(C, BT));
    c->blk.resize(c_.layers);
    for (auto& b : c->blk) {
      b.ln1.Allocate(C, BT);
      b.ln2.Allocate(C, BT);
      for (nn::Mat<T>* m :
           {&b.h1,    &b.q,   &b.k,  &b.v,   &b.yh, &b.a,   &b.amask, &b.x1, &b.h2, &b.m,
            &b.mmask, &b.dx1, &b.dm, &b.dh2, &b.da, &b.dyh, &b.dq,    &b.dk, &b.dv, &b.dh1})
        m->resize(C, BT);
      for (nn::Mat<T>* m : {&b.fz, &b.fh, &b.dfh}) m->resize(4 * C, BT);
      b.att.setZero(TT, TT * B * NH);
      b.att_rng.assign(B * NH, Rng(0));
      b.dp.resize(TT, TT);
      b.ds.resize(TT, TT);
    }
    c->lnf.Allocate(C, BT);
    c->z.resize(C, BT);
    c->dz.resize(C, BT);
    c->logits.resize(V, BT);
    c->cols.assign(M, {});
    for (int b = 0; b < B; ++b)
      for (int t = 0; t < TT; ++t) c->cols[t % M].push_back(b * TT + t);
    c->zg.resize(M);
    c->lg.resize(M);
    for (int m = 0; m < M; ++m) {
      c->zg[m].resize(C, int(c->cols[m].size()));
      c->lg[m].resize(V, int(c->cols[m].size()));
    }
  }

  // tokens (B*T bins, token t of sequence b at b*T + t, type t % M) -> c->logits (V x BT):
  // column b*T + t scores token t + 1. Rng is drawn only when training with dropout.
  void Forward(const nn::ParamStore<T>& ps, const int32_t* tokens, bool training, Rng& rng,
               TtCache<T>* c) const {
    const int B = c->B, TT = c->TT, M = c_.transition_dim(), V = c_.bins, L = c_.layers;
    c->training = training;
    const nn::Dropout<T> drop(c_.dropout, nn::MaskDraw::kLanes);
    // token + position embedding, embedding dropout
    for (int b = 0; b < B; ++b)
      for (int t = 0; t < TT; ++t) {
        const int32_t tok = tokens[b * TT + t];
        AFB_CHECK(tok >= 0 && tok < V, "TtNet: token {} at ({}, {}) not in [0, {})", tok, b, t, V);
        c->ids[b * TT + t] = (t % M) * V + tok;
      }
    tok_emb_.Forward(ps, c->ids.data(), c->e);
    const auto pos = ps.Param(pos_emb_);
    for (int b = 0; b < B; ++b) c->e.middleCols(b * TT, TT) += pos.leftCols(TT);
    drop.Forward(training, rng, c->e, &c->emask, c->x[0]);
    // blocks, final LayerNorm
    for (int l = 0; l < L; ++l) BlockForward(ps, l, training, rng, c);
    ln_f_.Forward(ps, c->x[L], &c->lnf, c->z);
    // per-type heads over gathered columns
    for (int m = 0; m < M; ++m) {
      const auto& cols = c->cols[m];
      for (size_t j = 0; j < cols.size(); ++j) c->zg[m].col(j) = c->z.col(cols[j]);
      heads_[m].Forward(ps, c->zg[m], c->lg[m]);
      for (size_t j = 0; j < cols.size(); ++j) c->logits.col(cols[j]) = c->lg[m].col(j);
    }
  }

  // dlogits (V x BT) -> grads += dL/dparams (after Forward on the same tokens and cache).
  void Backward(const nn::ParamStore<T>& ps, nn::CMatRef<T> dlogits, TtCache<T>* c,
                nn::ParamStore<T>* grads) const {
    const int B = c->B, TT = c->TT, M = c_.transition_dim(), L = c_.layers;
    const nn::Dropout<T> drop(c_.dropout, nn::MaskDraw::kLanes);
    // heads
    c->dz.setZero();
    for (int m = 0; m < M; ++m) {
      const auto& cols = c->cols[m];
      const int n = int(cols.size());
      if (n == 0) continue;
      c->dlg.resize(c_.bins, n);
      c->dzg.setZero(c_.hidden, n);
      for (int j = 0; j < n; ++j) c->dlg.col(j) = dlogits.col(cols[j]);
      heads_[m].Backward(ps, c->zg[m], c->dlg, c->dzg, grads);
      for (int j = 0; j < n; ++j) c->dz.col(cols[j]) = c->dzg.col(j);
    }
    // final LayerNorm, blocks in reverse
    c->dx[L].setZero();
    ln_f_.Backward(ps, &c->lnf, c->dz, c->dx[L], grads);
    for (int l = L - 1; l >= 0; --l) BlockBackward(ps, l, c, grads);
    // embedding dropout, position table, token table
    c->e.setZero();  // reused as the embedding gradient
    drop.Backward(c->training, c->emask, c->dx[0], c->e);
    if (grads) {
      auto gpos = grads->Grad(pos_emb_);
      for (int b = 0; b < B; ++b) gpos.leftCols(TT) += c->e.middleCols(b * TT, TT);
    }
    tok_emb_.Backward(c->ids.data(), c->e, grads);
  }

  // Multiply-adds of one forward over B sequences of T tokens.
  int64_t ForwardMacs(int B, int TT) const {
    const int64_t C = c_.hidden, BT = int64_t{B} * TT;
    return c_.layers * (BT * 12 * C * C + int64_t{B} * TT * TT * C) + BT * C * c_.bins;
  }

  // --- layers, for the incremental planner ---
  struct Block {
    nn::LayerNorm<T> ln1, ln2;
    nn::Linear<T> q, k, v, proj, fc, fc2;
  };
  const nn::Embedding<T>& tok_emb() const { return tok_emb_; }
  const nn::ParamSlice& pos_emb() const { return pos_emb_; }
  const std::vector<Block>& blocks() const { return blocks_; }
  const nn::LayerNorm<T>& ln_f() const { return ln_f_; }
  const std::vector<nn::Linear<T>>& heads() const { return heads_; }

  // Whether a query may attend to key position j (causality is checked separately): value
  // tokens are hidden from every query.
  static bool KeyVisible(int j, int M) { return j % M != M - 1; }

 private:
  // One (sequence, head)'s probabilities P (TT x TT) through attention dropout: P itself when not
  // dropping, else c->att_drop = P * c->att_mask after one mask draw over the whole block from
  // *rng (advanced).
  nn::CMatRef<T> DropAttention(bool dropping, nn::CMatRef<T> P, Rng* rng, TtCache<T>* c) const {
    if (!dropping) return P;
    nn::DropoutMaskLanes<T>(*rng, c_.dropout, T(1.0 / (1.0 - c_.dropout)), c->att_mask.data(),
                            int64_t{c->TT} * c->TT);
    c->att_drop = P.cwiseProduct(c->att_mask);
    return c->att_drop;
  }

  void BlockForward(const nn::ParamStore<T>& ps, int l, bool training, Rng& rng,
                    TtCache<T>* c) const {
    const Block& blk = blocks_[l];
    TtBlockCache<T>& bc = c->blk[l];
    const int B = c->B, TT = c->TT, NH = c_.heads, hs = c_.hidden / NH;
    const T scale = T(1) / std::sqrt(T(hs));
    const nn::Dropout<T> drop(c_.dropout, nn::MaskDraw::kLanes);
    const nn::Mat<T>& x = c->x[l];
    // h1 = LN1(x); q, k, v
    blk.ln1.Forward(ps, x, &bc.ln1, bc.h1);
    blk.q.Forward(ps, bc.h1, bc.q);
    blk.k.Forward(ps, bc.h1, bc.k);
    blk.v.Forward(ps, bc.h1, bc.v);
    // masked causal softmax attention per (sequence, head), attention dropout
    const bool dropping = drop.Active(training);
    for (int b = 0; b < B; ++b)
      for (int h = 0; h < NH; ++h) {
        const int col = (b * NH + h) * TT;
        auto P = bc.att.middleCols(col, TT);
        // per block of queries [q0, q1), the keys before q1 only (later ones are causally hidden:
        // their probabilities stay the exact 0 AllocateCache wrote)
        for (int q0 = 0; q0 < TT; q0 += kQueryBlock) {
          const int q1 = std::min(TT, q0 + kQueryBlock), n = q1 - q0;
          auto Pb = P.block(0, q0, q1, n);
          nn::Gemm<T>(bc.k.block(h * hs, b * TT, hs, q1), true,
                      bc.q.block(h * hs, b * TT + q0, hs, n), false, Pb, false);
          // softmax per query column over its visible keys, vectorised: hidden keys get -1e30
          // before the column max and exactly 0 after exp
          auto mx = c->colmax.segment(q0, n);
          Pb.array() = Pb.array() * scale + c->bias.block(0, q0, q1, n).array();
          mx = Pb.colwise().maxCoeff();
          Pb.array().rowwise() -= mx.array();
          Pb.array() = Pb.array().exp() * c->vis.block(0, q0, q1, n).array();
          mx = Pb.colwise().sum();
          Pb.array().rowwise() /= mx.array();
        }
        bc.att_rng[b * NH + h] = rng;
        const nn::CMatRef<T> Pd = DropAttention(dropping, P, &rng, c);
        for (int q0 = 0; q0 < TT; q0 += kQueryBlock) {
          const int q1 = std::min(TT, q0 + kQueryBlock), n = q1 - q0;
          nn::Gemm<T>(bc.v.block(h * hs, b * TT, hs, q1), false, Pd.block(0, q0, q1, n), false,
                      bc.yh.block(h * hs, b * TT + q0, hs, n), false);
        }
      }
    // x1 = x + Dropout(proj(yh))
    blk.proj.Forward(ps, bc.yh, bc.a);
    drop.Forward(training, rng, bc.a, &bc.amask, bc.x1);
    bc.x1 += x;
    // y = x1 + Dropout(fc2(GELU(fc(LN2(x1)))))
    blk.ln2.Forward(ps, bc.x1, &bc.ln2, bc.h2);
    blk.fc.Forward(ps, bc.h2, bc.fz);
    bc.fh.array() = T(0.5) * bc.fz.array() * (T(1) + (bc.fz.array() * T(M_SQRT1_2)).erf());
    blk.fc2.Forward(ps, bc.fh, bc.m);
    drop.Forward(training, rng, bc.m, &bc.mmask, c->x[l + 1]);
    c->x[l + 1] += bc.x1;
  }

  // dx[l + 1] -> dx[l] (overwritten), grads +=
  void BlockBackward(const nn::ParamStore<T>& ps, int l, TtCache<T>* c,
                     nn::ParamStore<T>* grads) const {
    const Block& blk = blocks_[l];
    TtBlockCache<T>& bc = c->blk[l];
    const int B = c->B, TT = c->TT, NH = c_.heads, hs = c_.hidden / NH;
    const T scale = T(1) / std::sqrt(T(hs));
    const nn::Dropout<T> drop(c_.dropout, nn::MaskDraw::kLanes);
    const bool training = c->training;
    const nn::Mat<T>& dy = c->dx[l + 1];
    // MLP branch: dx1 = dy + LN2'(fc'(GELU'(fc2'(drop'(dy)))))
    bc.dx1 = dy;
    bc.dm.setZero();
    drop.Backward(training, bc.mmask, dy, bc.dm);
    bc.dfh.setZero();
    blk.fc2.Backward(ps, bc.fh, bc.dm, bc.dfh, grads);
    const T inv_sqrt_2pi = T(0.3989422804014327);
    const auto z = bc.fz.array();
    bc.dfh.array() *= T(0.5) * (T(1) + (z * T(M_SQRT1_2)).erf()) +
                      z * inv_sqrt_2pi * (T(-0.5) * z.square()).exp();
    bc.dh2.setZero();
    blk.fc.Backward(ps, bc.h2, bc.dfh, bc.dh2, grads);
    blk.ln2.Backward(ps, &bc.ln2, bc.dh2, bc.dx1, grads);
    // attention branch: da = drop'(dx1), dyh = proj'(da)
    bc.da.setZero();
    drop.Backward(training, bc.amask, bc.dx1, bc.da);
    bc.dyh.setZero();
    blk.proj.Backward(ps, bc.yh, bc.da, bc.dyh, grads);
    const bool dropping = drop.Active(training);
    for (int b = 0; b < B; ++b)
      for (int h = 0; h < NH; ++h) {
        const int col = (b * NH + h) * TT;
        const auto P = bc.att.middleCols(col, TT);
        Rng r = bc.att_rng[b * NH + h];
        const nn::CMatRef<T> Pd = DropAttention(dropping, P, &r, c);
        const auto dYh = bc.dyh.block(h * hs, b * TT, hs, TT);
        // by blocks of [k0, k1) keys / queries: key j only meets queries i >= j (P = 0 above)
        for (int k0 = 0; k0 < TT; k0 += kQueryBlock) {
          const int k1 = std::min(TT, k0 + kQueryBlock), n = k1 - k0;
          // dV = dYh Pd^T over the queries from k0 on;  dP = V^T dYh over the keys before k1
          // (through the dropout mask)
          nn::Gemm<T>(dYh.middleCols(k0, TT - k0), false, Pd.block(k0, k0, n, TT - k0), true,
                      bc.dv.block(h * hs, b * TT + k0, hs, n), false);
          auto dPb = bc.dp.block(0, k0, k1, n);
          nn::Gemm<T>(bc.v.block(h * hs, b * TT, hs, k1), true, dYh.middleCols(k0, n), false, dPb,
                      false);
          if (dropping) dPb.array() *= c->att_mask.block(0, k0, k1, n).array();  // drawn again
          // softmax backward per query: dS = P (dP - <P, dP>) * scale (zero where masked)
          for (int i = k0; i < k1; ++i) {
            const auto p = P.col(i).head(k1);
            const T dot = p.dot(bc.dp.col(i).head(k1));
            bc.ds.col(i).head(k1) =
                (p.array() * (bc.dp.col(i).head(k1).array() - dot) * scale).matrix();
          }
        }
        // dQ = K dS over the keys before each block's end;  dK = Q dS^T over the queries from
        // each block's start
        for (int k0 = 0; k0 < TT; k0 += kQueryBlock) {
          const int k1 = std::min(TT, k0 + kQueryBlock), n = k1 - k0;
          nn::Gemm<T>(bc.k.block(h * hs, b * TT, hs, k1), false, bc.ds.block(0, k0, k1, n), false,
                      bc.dq.block(h * hs, b * TT + k0, hs, n), false);
          nn::Gemm<T>(bc.q.block(h * hs, b * TT + k0, hs, TT - k0), false,
                      bc.ds.block(k0, k0, n, TT - k0), true,
                      bc.dk.block(h * hs, b * TT + k0, hs, n), false);
        }
      }
    bc.dh1.setZero();
    blk.q.Backward(ps, bc.h1, bc.dq, bc.dh1, grads);
    blk.k.Backward(ps, bc.h1, bc.dk, bc.dh1, grads);
    blk.v.Backward(ps, bc.h1, bc.dv, bc.dh1, grads);
    // dx = dx1 + LN1'(dh1)
    c->dx[l] = bc.dx1;
    blk.ln1.Backward(ps, &bc.ln1, bc.dh1, c->dx[l], grads);
  }

  TtConfig c_;
  nn::ParamStore<T> ps_;
  nn::Embedding<T> tok_emb_;
  nn::ParamSlice pos_emb_;
  std::vector<Block> blocks_;
  nn::LayerNorm<T> ln_f_;
  std::vector<nn::Linear<T>> heads_;
};

// ---------------------------------------------------------------------------------------------
// Token streams of a dataset: per transition the D state bins, the reward bin and the value bin.
// value_t = sum_{j >= 1} gamma^(j-1) r_{t+j} inside the trajectory (Faster-TT join_trajectory:
// the FUTURE rewards only, no bootstrap past the trajectory's end).

// rewards (n) of one trajectory -> values (n)
inline void DiscountedFutureRewards(const float* rewards, int64_t n, double gamma, float* values) {
  double acc = 0;  // sum_{j > t} gamma^(j - t - 1) r_j
  for (int64_t t = n - 1; t >= 0; --t) {
    values[t] = float(acc);
    acc = rewards[t] + gamma * acc;
  }
}

}  // namespace afb::planners
