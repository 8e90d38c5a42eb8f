// Causal multi-head self-attention and the post-LayerNorm GPT block AFDT uses (facts.md §1.4).
//
// Tokens are columns: x (C x B*T), token t of sequence b is column b*T + t. NH heads of size
// hs = C/NH. Parameter names follow the reference code (attention.q_net, ..., mlp.0, mlp.2,
// ln1, ln2) so its checkpoints map one to one.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <unsupported/Eigen/SpecialFunctions>

#include "algos/nn/layers.h"

namespace afb::nn {

// Causal softmax of one query's scores, in place: p[0..keys) <- softmax(scale * p[0..keys)),
// p[keys..rows) <- 0 (the keys the query may not see). Shared by training (CausalSelfAttention)
// and incremental planning (planners::AfdtPlanner), so both compute the same probabilities.
template <typename T>
void CausalSoftmaxColumn(T* p, int keys, int rows, T scale) {
  T mx = -std::numeric_limits<T>::infinity();
  for (int j = 0; j < keys; ++j) mx = std::max(mx, p[j] * scale);
  T sum = 0;
  for (int j = 0; j < keys; ++j) {
    p[j] = std::exp(p[j] * scale - mx);
    sum += p[j];
  }
  for (int j = 0; j < keys; ++j) p[j] /= sum;
  for (int j = keys; j < rows; ++j) p[j] = 0;
}

// Which tokens of each sequence are queries: positions offset, offset + stride, ... < T. Every
// token is a key. The full layout (stride 1, offset 0) is ordinary self-attention; AFDT's last
// block asks only its RTG tokens (stride 2, offset 1), the only outputs its loss reads, which
// skips the query, projection and MLP work of the other half (the outputs it does compute are
// the full layout's, because keys and values still cover every token).
struct QueryLayout {
  int stride = 1, offset = 0;
  bool full() const { return stride == 1 && offset == 0; }
  int Count(int T) const { return T > offset ? (T - offset + stride - 1) / stride : 0; }
  int Pos(int i) const { return offset + stride * i; }
};

template <typename T>
struct AttentionCache {
  int B = 0, T_ = 0, Tq = 0;
  QueryLayout layout;
  Mat<T> xq;          // (C x B*Tq) the query tokens' inputs (gathered; empty for the full layout)
  Mat<T> q;           // (C x B*Tq) query projections
  Mat<T> k, v;        // (C x BT) key and value projections
  Mat<T> att;         // (T x Tq*B*NH) softmax probabilities, block (b, h) is columns
                      //   [(b*NH+h)*Tq, +Tq); att(j, i) = weight of key j for query i
  Mat<T> att_mask;    // same shape: attention-dropout mask (training only)
  Mat<T> att_drop;    // same shape: att * att_mask
  Mat<T> yh;          // (C x B*Tq) concatenated head outputs
  Mat<T> out;         // (C x B*Tq) output projection, before resid dropout
  Mat<T> resid_mask;  // (C x B*Tq)
  Mat<T> dyh, dout;   // backward workspace (C x B*Tq)
  Mat<T> dq, dxq;     // (C x B*Tq)
  Mat<T> dk, dv;      // (C x BT)
  Mat<T> dp, ds;      // (T x Tq) per-head workspace
  bool training = false;

  void Allocate(int C, int NH, int B_, int T_len, QueryLayout lay = {}) {
    B = B_;
    T_ = T_len;
    layout = lay;
    Tq = lay.Count(T_len);
    AFB_CHECK(lay.stride >= 1 && lay.offset >= 0 && Tq >= 1,
              "attention query layout: stride {} offset {} leaves no query in {} tokens",
              lay.stride, lay.offset, T_len);
    const int BT = B * T_len, BQ = B * Tq;
    for (Mat<T>* m : {&k, &v, &dk, &dv}) m->resize(C, BT);
    for (Mat<T>* m : {&q, &yh, &out, &resid_mask, &dyh, &dout, &dq}) m->resize(C, BQ);
    for (Mat<T>* m : {&xq, &dxq}) m->resize(lay.full() ? 0 : C, lay.full() ? 0 : BQ);
    for (Mat<T>* m : {&att, &att_mask, &att_drop}) m->resize(T_len, Tq * B * NH);
    dp.resize(T_len, Tq);
    ds.resize(T_len, Tq);
  }
  // The query tokens' inputs: x itself for the full layout, else the gathered copy.
  CMatRef<T> QueryInput(CMatRef<T> x) const { return layout.full() ? x : CMatRef<T>(xq); }
};

// Copies the layout's query columns of x (C x B*T) into xq (C x B*Tq), or adds dq's columns back
// onto dx's (scatter).
template <typename T>
void GatherQueries(const QueryLayout& lay, int B, int TT, CMatRef<T> x, MatRef<T> xq) {
  const int Tq = lay.Count(TT);
  for (int b = 0; b < B; ++b)
    for (int i = 0; i < Tq; ++i) xq.col(b * Tq + i) = x.col(b * TT + lay.Pos(i));
}
template <typename T>
void ScatterAddQueries(const QueryLayout& lay, int B, int TT, CMatRef<T> dq, MatRef<T> dx) {
  const int Tq = lay.Count(TT);
  for (int b = 0; b < B; ++b)
    for (int i = 0; i < Tq; ++i) dx.col(b * TT + lay.Pos(i)) += dq.col(b * Tq + i);
}

template <typename T>
class CausalSelfAttention {
 public:
  CausalSelfAttention() = default;
  CausalSelfAttention(ParamStore<T>* ps, const std::string& name, int C, int NH, double attn_pdrop,
                      double resid_pdrop)
      : C_(C), NH_(NH), attn_drop_(attn_pdrop), resid_drop_(resid_pdrop) {
    AFB_CHECK(NH > 0 && C % NH == 0, "channels {} not divisible by {} heads", C, NH);
    q_ = Linear<T>(ps, name + ".q_net", C, C);
    k_ = Linear<T>(ps, name + ".k_net", C, C);
    v_ = Linear<T>(ps, name + ".v_net", C, C);
    proj_ = Linear<T>(ps, name + ".proj_net", C, C);
  }
  void Init(ParamStore<T>* ps, Rng& rng) const {
    for (const auto* l : {&q_, &k_, &v_, &proj_}) l->Init(ps, rng);
  }
  void AllocateCache(AttentionCache<T>* c, int B, int T_len, QueryLayout layout = {}) const {
    c->Allocate(C_, NH_, B, T_len, layout);
  }

  // x (C x BT) -> y (C x B*Tq), the outputs at the cache layout's query tokens. Rng is drawn
  // only when training with dropout.
  void Forward(const ParamStore<T>& ps, CMatRef<T> x, bool training, Rng& rng, AttentionCache<T>* c,
               MatRef<T> y) const {
    const int B = c->B, TT = c->T_, Tq = c->Tq, hs = C_ / NH_;
    const QueryLayout lay = c->layout;
    const T scale = T(1) / std::sqrt(T(hs));
    c->training = training;
    // q = Linear(x at the queries), k, v = Linear(x)
    if (!lay.full()) GatherQueries<T>(lay, B, TT, x, c->xq);
    q_.Forward(ps, c->QueryInput(x), c->q);
    k_.Forward(ps, x, c->k);
    v_.Forward(ps, x, c->v);
    const bool drop = attn_drop_.Active(training);
    const T keep = drop ? T(1.0 / (1.0 - attn_drop_.p())) : T(1);
    for (int b = 0; b < B; ++b)
      for (int h = 0; h < NH_; ++h) {
        const int col = (b * NH_ + h) * Tq;
        const auto Q = c->q.block(h * hs, b * Tq, hs, Tq);  // (hs x Tq)
        const auto K = c->k.block(h * hs, b * TT, hs, TT);  // (hs x T)
        const auto V = c->v.block(h * hs, b * TT, hs, TT);
        auto P = c->att.middleCols(col, Tq);  // (T x Tq)
        // scores S(j, i) = k_j . q_i / sqrt(hs)
        P.noalias() = K.transpose() * Q;
        // causal softmax over keys j <= pos(i), per query column i
        for (int i = 0; i < Tq; ++i)
          CausalSoftmaxColumn<T>(P.col(i).data(), lay.Pos(i) + 1, TT, scale);
        // attention dropout (drawn for the visible keys only), then y_h = V P
        auto Pd = c->att_drop.middleCols(col, Tq);
        if (drop) {
          auto mask = c->att_mask.middleCols(col, Tq);
          for (int i = 0; i < Tq; ++i) {
            const int keys = lay.Pos(i) + 1;
            DropoutMask<T>(rng, attn_drop_.p(), keep, mask.col(i).data(), keys);
            mask.col(i).tail(TT - keys).setZero();
          }
          Pd = P.cwiseProduct(mask);
        } else {
          Pd = P;
        }
        c->yh.block(h * hs, b * Tq, hs, Tq).noalias() = V * Pd;
      }
    // y = dropout(proj(y_h))
    proj_.Forward(ps, c->yh, c->out);
    resid_drop_.Forward(training, rng, c->out, &c->resid_mask, y);
  }

  // dy (C x B*Tq) -> dx (C x BT) += ..., grads += ...
  void Backward(const ParamStore<T>& ps, CMatRef<T> x, AttentionCache<T>* c, CMatRef<T> dy,
                MatRef<T> dx, ParamStore<T>* grads) const {
    const int B = c->B, TT = c->T_, Tq = c->Tq, hs = C_ / NH_;
    const QueryLayout lay = c->layout;
    const T scale = T(1) / std::sqrt(T(hs));
    // resid dropout and output projection (both write their first result: no zeroing)
    resid_drop_.BackwardInto(c->training, c->resid_mask, dy, c->dout);
    proj_.Backward(ps, c->yh, c->dout, c->dyh, grads, false, /*overwrite_dx=*/true);
    for (int b = 0; b < B; ++b)
      for (int h = 0; h < NH_; ++h) {
        const int col = (b * NH_ + h) * Tq;
        const auto Q = c->q.block(h * hs, b * Tq, hs, Tq);
        const auto K = c->k.block(h * hs, b * TT, hs, TT);
        const auto V = c->v.block(h * hs, b * TT, hs, TT);
        const auto P = c->att.middleCols(col, Tq);
        const auto Pd = c->att_drop.middleCols(col, Tq);
        const auto dYh = c->dyh.block(h * hs, b * Tq, hs, Tq);
        // dV = dYh Pd^T;  dP = V^T dYh (then through the dropout mask)
        c->dv.block(h * hs, b * TT, hs, TT).noalias() = dYh * Pd.transpose();
        c->dp.noalias() = V.transpose() * dYh;
        if (attn_drop_.Active(c->training))
          c->dp.array() *= c->att_mask.middleCols(col, Tq).array();
        // softmax backward per query column: dS = P * (dP - <P, dP>), times the 1/sqrt(hs) scale
        for (int i = 0; i < Tq; ++i) {
          const int keys = lay.Pos(i) + 1;
          const T dot = P.col(i).head(keys).dot(c->dp.col(i).head(keys));
          c->ds.col(i).head(keys) =
              (P.col(i).head(keys).array() * (c->dp.col(i).head(keys).array() - dot) * scale)
                  .matrix();
          c->ds.col(i).tail(TT - keys).setZero();
        }
        // dQ = K dS;  dK = Q dS^T
        c->dq.block(h * hs, b * Tq, hs, Tq).noalias() = K * c->ds;
        c->dk.block(h * hs, b * TT, hs, TT).noalias() = Q * c->ds.transpose();
      }
    // back through the q, k, v projections
    if (lay.full() || !dx.size()) {
      q_.Backward(ps, c->QueryInput(x), c->dq, dx, grads);
    } else {
      q_.Backward(ps, c->xq, c->dq, c->dxq, grads, false, /*overwrite_dx=*/true);
      ScatterAddQueries<T>(lay, B, TT, c->dxq, dx);
    }
    k_.Backward(ps, x, c->dk, dx, grads);
    v_.Backward(ps, x, c->dv, dx, grads);
  }

  int channels() const { return C_; }
  int heads() const { return NH_; }
  // Sub-layers, for incremental (key/value-cached) inference outside this class.
  const Linear<T>& q_net() const { return q_; }
  const Linear<T>& k_net() const { return k_; }
  const Linear<T>& v_net() const { return v_; }
  const Linear<T>& proj_net() const { return proj_; }

 private:
  int C_ = 0, NH_ = 1;
  Dropout<T> attn_drop_, resid_drop_;
  Linear<T> q_, k_, v_, proj_;
};

// ---------------------------------------------------------------------------------------------
// Post-LayerNorm GPT block (min-DT / AFDT):  x1 = LN1(x + Attn(x));  y = LN2(x1 + MLP(x1)),
// MLP = Linear(C, 4C) -> GELU -> Linear(4C, C) -> Dropout.
template <typename T>
struct GptBlockCache {
  AttentionCache<T> attn;
  int BQ = 0;        // B*Tq output tokens (the attention layout's queries)
  Mat<T> a, r1, h1;  // (C x BQ): attention out, x + a, LN1 out
  LayerNormCache<T> ln1, ln2;
  Mat<T> fz, fh;             // (4C x BQ): fc pre-activation, GELU out
  Mat<T> m, mask, r2;        // (C x BQ): proj out, dropout mask, h1 + dropout(m)
  Mat<T> dr2, dh1, dm, dr1;  // (C x BQ) backward workspace
  Mat<T> dfh;                // (4C x BQ)
  bool training = false;
};

template <typename T>
class GptBlock {
 public:
  GptBlock() = default;
  GptBlock(ParamStore<T>* ps, const std::string& name, int C, int NH, double pdrop)
      : C_(C),
        attn_(ps, name + ".attention", C, NH, pdrop, pdrop),
        fc_(ps, name + ".mlp.0", C, 4 * C),
        proj_(ps, name + ".mlp.2", 4 * C, C),
        drop_(pdrop),
        ln1_(ps, name + ".ln1", C),
        ln2_(ps, name + ".ln2", C) {}

  // PyTorch defaults everywhere (the reference uses no GPT-2 init).
  void Init(ParamStore<T>* ps, Rng& rng) const {
    attn_.Init(ps, rng);
    fc_.Init(ps, rng);
    proj_.Init(ps, rng);
    ln1_.Init(ps);
    ln2_.Init(ps);
  }

  // `layout`: which tokens the block outputs (all by default; see QueryLayout).
  void AllocateCache(GptBlockCache<T>* c, int B, int T_len, QueryLayout layout = {}) const {
    attn_.AllocateCache(&c->attn, B, T_len, layout);
    const int BQ = B * c->attn.Tq;
    c->BQ = BQ;
    for (Mat<T>* m :
         {&c->a, &c->r1, &c->h1, &c->m, &c->mask, &c->r2, &c->dr2, &c->dh1, &c->dm, &c->dr1})
      m->resize(C_, BQ);
    for (Mat<T>* m : {&c->fz, &c->fh, &c->dfh}) m->resize(4 * C_, BQ);
    c->ln1.Allocate(C_, BQ);
    c->ln2.Allocate(C_, BQ);
  }

  // x (C x BT) -> y (C x BQ)
  void Forward(const ParamStore<T>& ps, CMatRef<T> x, bool training, Rng& rng, GptBlockCache<T>* c,
               MatRef<T> y) const {
    c->training = training;
    // x1 = LN1(x + Attn(x)) at the output tokens
    attn_.Forward(ps, x, training, rng, &c->attn, c->a);
    c->r1 = c->attn.QueryInput(x) + c->a;
    ln1_.Forward(ps, c->r1, &c->ln1, c->h1);
    // y = LN2(x1 + Dropout(Linear(GELU(Linear(x1)))))
    fc_.Forward(ps, c->h1, c->fz);
    // GELU, vectorised (Eigen's erf; the scalar std::erf loop was ~15% of an AFDT update)
    c->fh.array() = T(0.5) * c->fz.array() * (T(1) + (c->fz.array() * T(M_SQRT1_2)).erf());
    proj_.Forward(ps, c->fh, c->m);
    drop_.Forward(training, rng, c->m, &c->mask, c->r2);
    c->r2 += c->h1;
    ln2_.Forward(ps, c->r2, &c->ln2, y);
  }

  // dy (C x BQ) -> dx (C x BT) += ..., grads += ...
  void Backward(const ParamStore<T>& ps, CMatRef<T> x, GptBlockCache<T>* c, CMatRef<T> dy,
                MatRef<T> dx, ParamStore<T>* grads) const {
    // LN2, then the residual splits into dh1 (skip) and the MLP branch. Each workspace's first
    // write overwrites it, so none needs zeroing.
    ln2_.Backward(ps, &c->ln2, dy, c->dr2, grads, /*overwrite_dx=*/true);
    c->dh1 = c->dr2;
    drop_.BackwardInto(c->training, c->mask, c->dr2, c->dm);
    proj_.Backward(ps, c->fh, c->dm, c->dfh, grads, false, /*overwrite_dx=*/true);
    // GELU backward in place on dfh (needs the pre-activation fz)
    // (vectorised: dfh *= Phi(z) + z phi(z))
    const T inv_sqrt_2pi = T(0.3989422804014327);
    const auto z = c->fz.array();
    c->dfh.array() *= T(0.5) * (T(1) + (z * T(M_SQRT1_2)).erf()) +
                      z * inv_sqrt_2pi * (T(-0.5) * z.square()).exp();
    fc_.Backward(ps, c->h1, c->dfh, c->dh1, grads);
    // LN1, then the residual splits into dx (skip, at the output tokens) and the attention branch
    ln1_.Backward(ps, &c->ln1, c->dh1, c->dr1, grads, /*overwrite_dx=*/true);
    const QueryLayout& lay = c->attn.layout;
    if (dx.size()) {
      if (lay.full())
        dx += c->dr1;
      else
        ScatterAddQueries<T>(lay, c->attn.B, c->attn.T_, c->dr1, dx);
    }
    attn_.Backward(ps, x, &c->attn, c->dr1, dx, grads);
  }

  int channels() const { return C_; }
  // Sub-layers, for incremental (key/value-cached) inference outside this class.
  const CausalSelfAttention<T>& attention() const { return attn_; }
  const Linear<T>& fc() const { return fc_; }
  const Linear<T>& mlp_proj() const { return proj_; }
  const LayerNorm<T>& ln1() const { return ln1_; }
  const LayerNorm<T>& ln2() const { return ln2_; }

 private:
  int C_ = 0;
  CausalSelfAttention<T> attn_;
  Linear<T> fc_, proj_;
  Dropout<T> drop_;
  LayerNorm<T> ln1_, ln2_;
};

}  // namespace afb::nn
