#include "algos/planners/afdt_planner.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unsupported/Eigen/SpecialFunctions>

#include "core/error.h"

namespace afb::planners {

using nn::Mat;

// Workspace of one env group [e0, e1): ne envs, M = ne * TK packed token columns at most.
struct AfdtPlanner::Group {
  int e0 = 0, e1 = 0;
  // new tokens
  Mat<float> s, r;          // (D x ne), (1 x ne) normalised state, scaled RTG
  std::vector<int32_t> ts;  // (ne)
  Mat<float> es, er, et;    // (C x ne)
  Mat<float> tok, tok_ln;   // (C x tps*ne)
  nn::LayerNormCache<float> tok_ln_cache;
  Mat<float> nq, nk, nv;  // (C x tps*ne) block-0 q, k, v of the new tokens
  // per env ranges of this step
  std::vector<int> len;       // (ne) window tokens
  std::vector<int> from;      // (ne) first token whose blocks >= 1 keys/values are recomputed
  std::vector<uint8_t> slid;  // (ne)
  // packed block workspace (C x M) / (4C x M)
  Mat<float> in, out, q, kk, vv, xq, yh, a, r1, h1, m, r2;
  Mat<float> fz, fh;
  std::vector<nn::LayerNormCache<float>> ln1, ln2;  // per column part
  std::vector<Mat<float>> att;                      // per part: (TK x TK) one head's weights
  // packed column layouts (Prepare): block input column j is env in_env[j]'s token in_pos[j];
  // env i's inputs start at in_off[i]; the last block's queries are one per env
  // (last_env is 0, 1, ... so that both layouts are read the same way)
  int min = 0;
  std::vector<int> in_env, in_pos, in_off, last_env, last_pos;
  struct Queries {
    int n;
    const int *env, *pos;
  };
  // Block queries: every input column, or in the last block one per env.
  Queries QueryLayout(bool last) const {
    if (last) return {e1 - e0, last_env.data(), last_pos.data()};
    return {min, in_env.data(), in_pos.data()};
  }
  Mat<float> pred;  // (D x ne)
  // full recompute (options.incremental = false): one cache per window length
  std::vector<AfdtCache<float>> full;
  Mat<float> ws, wr;        // (D x K), (1 x K)
  std::vector<int32_t> wt;  // (K)
  Rng rng{0};
};

AfdtPlanner::AfdtPlanner(std::shared_ptr<const AfdtNet<float>> net, PlannerStats stats,
                         const AfdtPlannerOptions& options)
    : net_(std::move(net)), stats_(std::move(stats)), options_(options) {
  AFB_CHECK(net_ != nullptr, "AfdtPlanner: no network");
  const size_t D = net_->config().state_dim;
  AFB_CHECK(stats_.state_mean.size() == D && stats_.state_std.size() == D &&
                stats_.delta_mean.size() == D && stats_.delta_std.size() == D,
            "AfdtPlanner: statistics sizes ({}, {}, {}, {}) differ from state_dim {}",
            stats_.state_mean.size(), stats_.state_std.size(), stats_.delta_mean.size(),
            stats_.delta_std.size(), D);
  AFB_CHECK(stats_.rtg_scale != 0, "AfdtPlanner: rtg_scale is 0");
  AFB_CHECK_GE(options_.threads, 1, "AfdtPlanner threads");
  AFB_CHECK_GE(options_.env_groups, 1, "AfdtPlanner env groups");
  AFB_CHECK_GE(options_.token_parts, 0, "AfdtPlanner token parts");
  if (!std::isnan(options_.rtg_target)) {
    AFB_CHECK(std::isfinite(options_.rtg_target), "AfdtPlanner: return-to-go target {}",
              options_.rtg_target);
    stats_.rtg_target = options_.rtg_target;
  }
  TK_ = net_->config().tokens_per_step() * net_->config().context_len;
}

AfdtPlanner::~AfdtPlanner() = default;

void AfdtPlanner::Allocate(int num_envs) {
  AFB_CHECK_GE(num_envs, 1, "AfdtPlanner::Allocate num_envs");
  const AfdtConfig& c = net_->config();
  const int N = num_envs, C = c.hidden, D = c.state_dim, K = c.context_len, TK = TK_;
  const int tps = c.tokens_per_step();
  num_envs_ = N;
  step_.assign(N, 0);
  start_.assign(N, 0);
  rtg_.assign(N, 0.0);
  planned_.assign(N, 0);
  hist_s_.setZero(D, K * N);
  hist_r_.setZero(1, K * N);
  hist_t_.assign(size_t(K) * N, 0);
  x0_.setZero(C, TK * N);
  q0_.setZero(C, TK * N);
  k_.assign(c.blocks, Mat<float>::Zero(C, TK * N));
  v_.assign(c.blocks, Mat<float>::Zero(C, TK * N));
  pred_.setZero(D, N);
  // contiguous env groups, fixed by env_groups (not by threads)
  const int G = std::min(options_.env_groups, N);
  parts_ = options_.token_parts > 0 ? options_.token_parts : (G == 1 ? 2 : 1);
  groups_.clear();
  for (int g = 0; g < G; ++g) {
    auto w = std::make_unique<Group>();
    w->e0 = int(int64_t{N} * g / G);
    w->e1 = int(int64_t{N} * (g + 1) / G);
    const int ne = w->e1 - w->e0, M = ne * TK;
    w->s.setZero(D, ne);
    w->r.setZero(1, ne);
    w->ts.assign(ne, 0);
    for (Mat<float>* x : {&w->es, &w->er, &w->et}) x->setZero(C, ne);
    for (Mat<float>* x : {&w->tok, &w->tok_ln, &w->nq, &w->nk, &w->nv}) x->setZero(C, tps * ne);
    w->tok_ln_cache.Allocate(C, tps * ne);
    w->len.assign(ne, 0);
    w->from.assign(ne, 0);
    w->slid.assign(ne, 0);
    for (Mat<float>* x : {&w->in, &w->out, &w->q, &w->kk, &w->vv, &w->xq, &w->yh, &w->a, &w->r1,
                          &w->h1, &w->m, &w->r2})
      x->setZero(C, M);
    w->fz.setZero(4 * C, M);
    w->fh.setZero(4 * C, M);
    const int P = parts_;
    w->ln1.resize(P);
    w->ln2.resize(P);
    w->att.resize(P);
    for (int p = 0; p < P; ++p) {
      w->ln1[p].Allocate(C, M);
      w->ln2[p].Allocate(C, M);
      w->att[p].setZero(TK, TK);
    }
    for (std::vector<int>* v : {&w->in_env, &w->in_pos}) v->assign(M, 0);
    for (std::vector<int>* v : {&w->in_off, &w->last_env, &w->last_pos}) v->assign(ne, 0);
    w->pred.setZero(D, ne);
    if (!options_.incremental) {
      w->full.resize(K);
      for (int S = 1; S <= K; ++S) net_->AllocateCache(&w->full[S - 1], 1, S);
      w->ws.setZero(D, K);
      w->wr.setZero(1, K);
      w->wt.assign(K, 0);
    }
    groups_.push_back(std::move(w));
  }
  const int threads = std::min(options_.threads, options_.incremental ? G * parts_ : G);
  team_ = threads > 1 ? std::make_unique<nn::TaskTeam>(threads) : nullptr;
  std::vector<uint8_t> all(N, 1);
  Reset(all);
}

void AfdtPlanner::Reset(std::span<const uint8_t> env_mask) {
  AFB_CHECK_EQ(int64_t(env_mask.size()), int64_t{num_envs_}, "AfdtPlanner::Reset mask size");
  for (int e = 0; e < num_envs_; ++e) {
    if (!env_mask[e]) continue;
    step_[e] = 0;
    start_[e] = 0;
    rtg_[e] = stats_.rtg_target / stats_.rtg_scale;
    planned_[e] = 0;
  }
}

namespace {
constexpr uint32_t kAfdtStateTag = 0x41464454;  // "AFDT"

void PutMat(BinaryWriter& w, const Mat<float>& m) {
  w.Put<int64_t>(m.rows());
  w.Put<int64_t>(m.cols());
  w.PutArray(m.data(), size_t(m.size()));
}
void GetMat(BinaryReader& r, Mat<float>* m, const char* name) {
  const int64_t rows = r.Get<int64_t>(), cols = r.Get<int64_t>();
  if (rows != m->rows() || cols != m->cols())
    Fail("{}: planner state {} is {}x{}, this planner has {}x{}", r.what(), name, rows, cols,
         m->rows(), m->cols());
  r.GetArrayExact(m->data(), uint64_t(m->size()));
}
}  // namespace

void AfdtPlanner::SaveState(BinaryWriter& w) const {
  w.Put<uint32_t>(kAfdtStateTag);
  w.PutString(kind());
  w.Put<int32_t>(num_envs_);
  w.PutVector(step_);
  w.PutVector(start_);
  w.PutVector(rtg_);
  w.PutVector(planned_);
  w.PutVector(hist_t_);
  PutMat(w, hist_s_);
  PutMat(w, hist_r_);
  PutMat(w, x0_);
  PutMat(w, q0_);
  for (const Mat<float>& m : k_) PutMat(w, m);
  for (const Mat<float>& m : v_) PutMat(w, m);
  PutMat(w, pred_);
}

void AfdtPlanner::LoadState(BinaryReader& r) {
  if (r.Get<uint32_t>() != kAfdtStateTag)
    Fail("{}: not an AFDT planner state (checkpoint from another planner?)", r.what());
  const std::string k = r.GetString();
  if (k != kind()) Fail("{}: planner state is for '{}', this planner is '{}'", r.what(), k, kind());
  const int n = r.Get<int32_t>();
  if (n != num_envs_)
    Fail("{}: planner state holds {} envs, this planner was allocated for {}", r.what(), n,
         num_envs_);
  auto get = [&](auto* v, const char* name) {
    const size_t want = v->size();
    r.GetVector(v, want);
    if (v->size() != want)
      Fail("{}: planner state {} has {} entries, expected {}", r.what(), name, v->size(), want);
  };
  get(&step_, "steps");
  get(&start_, "window starts");
  get(&rtg_, "returns-to-go");
  get(&planned_, "plan flags");
  get(&hist_t_, "timesteps");
  GetMat(r, &hist_s_, "states");
  GetMat(r, &hist_r_, "rtgs");
  GetMat(r, &x0_, "x0");
  GetMat(r, &q0_, "q0");
  for (Mat<float>& m : k_) GetMat(r, &m, "keys");
  for (Mat<float>& m : v_) GetMat(r, &m, "values");
  GetMat(r, &pred_, "prediction");
}

void AfdtPlanner::Observe(const float* /*obs_next*/, const float* reward) {
  for (int e = 0; e < num_envs_; ++e) {
    AFB_CHECK(planned_[e], "AfdtPlanner::Observe for env {} without a Plan at step {}", e,
              step_[e]);
    // R(t+1) = R(t) - r(t) / scale  (the step's tokens are already in the context)
    rtg_[e] -= double(reward[e]) / stats_.rtg_scale;
    ++step_[e];
    planned_[e] = 0;
  }
}

void AfdtPlanner::Plan(const float* obs, float* goal) {
  AFB_CHECK(num_envs_ > 0, "AfdtPlanner::Plan before Allocate");
  if (options_.incremental) {
    PlanIncremental(obs);
  } else {
    auto run = [&](int g) { PlanGroupFull(groups_[g].get(), obs); };
    if (team_)
      team_->Run(int(groups_.size()), run);
    else
      for (int g = 0; g < int(groups_.size()); ++g) run(g);
  }
  // goal = obs + pred * delta_std + delta_mean
  const int D = obs_dim();
  for (int e = 0; e < num_envs_; ++e)
    for (int d = 0; d < D; ++d)
      goal[e * D + d] = obs[e * D + d] + pred_(d, e) * stats_.delta_std[d] + stats_.delta_mean[d];
}

namespace {

// Moves columns [from, from + n) of m to [to, to + n), to < from (ascending copy is safe).
void ShiftLeft(Mat<float>* m, int to, int from, int n) {
  for (int j = 0; j < n; ++j) m->col(to + j) = m->col(from + j);
}

// out = GELU(in), PyTorch's exact form, with Eigen's vectorised erf.
void Gelu(const Eigen::Ref<const Mat<float>>& in, Eigen::Ref<Mat<float>> out) {
  out.array() = 0.5f * in.array() * (1.0f + (in.array() * float(M_SQRT1_2)).erf());
}

}  // namespace

void AfdtPlanner::Prepare(Group* g, const float* obs) {
  const AfdtNet<float>& net = *net_;
  const AfdtConfig& c = net.config();
  const nn::ParamStore<float>& ps = net.params();
  const int D = c.state_dim, K = c.context_len, TK = TK_, L = c.blocks;
  const int tps = c.tokens_per_step();
  const int ne = g->e1 - g->e0;

  // --- window bookkeeping: slide the context-free caches when the window moves ---
  for (int i = 0; i < ne; ++i) {
    const int e = g->e0 + i;
    const int64_t t = step_[e];
    const int S = int(std::min<int64_t>(t + 1, K));
    const int64_t begin = t + 1 - S;
    g->slid[i] = begin != start_[e];
    if (g->slid[i]) {
      AFB_CHECK_EQ(begin, start_[e] + 1, "AfdtPlanner: env {} window moved by more than a step", e);
      const int base = e * TK;
      for (Mat<float>* m : {&x0_, &q0_, &k_[0], &v_[0]}) ShiftLeft(m, base, base + tps, TK - tps);
      if (options_.sliding_cache)
        for (int l = 1; l < L; ++l)
          for (Mat<float>* m : {&k_[l], &v_[l]}) ShiftLeft(m, base, base + tps, TK - tps);
      start_[e] = begin;
    }
    g->len[i] = tps * S;
    g->from[i] = (g->slid[i] && L > 1 && !options_.sliding_cache) ? 0 : g->len[i] - tps;
    // new step's inputs: normalised state, running RTG, timestep
    for (int d = 0; d < D; ++d)
      g->s(d, i) = (obs[e * D + d] - stats_.state_mean[d]) / stats_.state_std[d];
    g->r(0, i) = float(rtg_[e]);
    g->ts[i] = int32_t(std::min<int64_t>(t, c.max_timestep - 1));
    planned_[e] = 1;
  }

  // --- embed the new tokens, block-0 q/k/v for them (context-free), into the caches ---
  net.embed_state().Forward(ps, g->s, g->es);
  net.embed_timestep().Forward(ps, g->ts.data(), g->et);
  if (c.use_rtg) net.embed_rtg().Forward(ps, g->r, g->er);
  for (int i = 0; i < ne; ++i) {
    g->tok.col(i * tps) = g->es.col(i) + g->et.col(i);
    if (c.use_rtg) g->tok.col(i * tps + 1) = g->er.col(i) + g->et.col(i);
  }
  net.embed_ln().Forward(ps, g->tok, &g->tok_ln_cache, g->tok_ln);
  const auto& attn0 = net.blocks()[0].attention();
  attn0.q_net().Forward(ps, g->tok_ln, g->nq);
  attn0.k_net().Forward(ps, g->tok_ln, g->nk);
  attn0.v_net().Forward(ps, g->tok_ln, g->nv);
  for (int i = 0; i < ne; ++i) {
    const int at = (g->e0 + i) * TK + g->len[i] - tps;
    x0_.middleCols(at, tps) = g->tok_ln.middleCols(i * tps, tps);
    q0_.middleCols(at, tps) = g->nq.middleCols(i * tps, tps);
    k_[0].middleCols(at, tps) = g->nk.middleCols(i * tps, tps);
    v_[0].middleCols(at, tps) = g->nv.middleCols(i * tps, tps);
  }

  // --- packed column layouts: block inputs are tokens [from, len) of each env, env after
  // env; the queries of a block are the same tokens, or the last token only in the last block
  g->min = 0;
  for (int i = 0; i < ne; ++i) {
    g->in_off[i] = g->min;
    for (int pos = g->from[i]; pos < g->len[i]; ++pos) {
      g->in_env[g->min] = i;
      g->in_pos[g->min++] = pos;
    }
  }
  for (int i = 0; i < ne; ++i) {
    g->last_env[i] = i;
    g->last_pos[i] = g->len[i] - 1;
  }
}

// Part p of P of [0, n): [n*p/P, n*(p+1)/P).
static inline std::pair<int, int> PartRange(int n, int p, int P) {
  return {int(int64_t{n} * p / P), int(int64_t{n} * (p + 1) / P)};
}

void AfdtPlanner::BlockKeys(Group* g, int l, int p) {
  const AfdtNet<float>& net = *net_;
  const nn::ParamStore<float>& ps = net.params();
  const int TK = TK_, L = net.config().blocks, P = parts_;
  const bool last = l == L - 1;
  const auto [mq, qenv, qpos] = g->QueryLayout(last);
  const auto& at = net.blocks()[l].attention();
  const auto [qa, qb] = PartRange(mq, p, P);
  if (l == 0) {
    // block 0: inputs and queries are cached per token
    for (int j = qa; j < qb; ++j) {
      const int col = (g->e0 + qenv[j]) * TK + qpos[j];
      g->xq.col(j) = x0_.col(col);
      g->q.col(j) = q0_.col(col);
    }
    return;
  }
  // keys/values of this block for this part's input columns, written into the cache
  const auto [ia, ib] = PartRange(g->min, p, P);
  if (ib > ia) {
    at.k_net().Forward(ps, g->in.middleCols(ia, ib - ia), g->kk.middleCols(ia, ib - ia));
    at.v_net().Forward(ps, g->in.middleCols(ia, ib - ia), g->vv.middleCols(ia, ib - ia));
    for (int j = ia; j < ib; ++j) {
      const int col = (g->e0 + g->in_env[j]) * TK + g->in_pos[j];
      k_[l].col(col) = g->kk.col(j);
      v_[l].col(col) = g->vv.col(j);
    }
  }
  if (qb > qa) {
    for (int j = qa; j < qb; ++j) {
      const int i = qenv[j];
      g->xq.col(j) = g->in.col(g->in_off[i] + qpos[j] - g->from[i]);
    }
    at.q_net().Forward(ps, g->xq.middleCols(qa, qb - qa), g->q.middleCols(qa, qb - qa));
  }
}

void AfdtPlanner::BlockRest(Group* g, int l, int p) {
  const AfdtNet<float>& net = *net_;
  const AfdtConfig& c = net.config();
  const nn::ParamStore<float>& ps = net.params();
  const int C = c.hidden, TK = TK_, L = c.blocks, P = parts_;
  const int NH = c.heads, hs = C / NH;
  const float scale = 1.0f / std::sqrt(float(hs));
  const bool last = l == L - 1;
  const auto [mq, qenv, qpos] = g->QueryLayout(last);
  const auto [qa, qb] = PartRange(mq, p, P);
  if (qb <= qa) return;
  const nn::GptBlock<float>& blk = net.blocks()[l];
  Mat<float>& att = g->att[p];

  // causal attention of each query over its env's window keys 0..its own position, a run of
  // consecutive queries of one env at a time
  for (int j0 = qa; j0 < qb;) {
    const int i = qenv[j0];
    int j1 = j0 + 1;
    while (j1 < qb && qenv[j1] == i) ++j1;
    const int e = g->e0 + i, nq = j1 - j0;
    const int len = qpos[j1 - 1] + 1;  // keys the run needs
    for (int h = 0; h < NH; ++h) {
      const auto Kw = k_[l].block(h * hs, e * TK, hs, len);  // (hs x len)
      const auto Vw = v_[l].block(h * hs, e * TK, hs, len);
      auto Pm = att.topLeftCorner(len, nq);  // (len x nq)
      Pm.noalias() = Kw.transpose() * g->q.block(h * hs, j0, hs, nq);
      for (int j = 0; j < nq; ++j)  // query j sees keys 0..qpos
        nn::CausalSoftmaxColumn<float>(Pm.col(j).data(), qpos[j0 + j] + 1, len, scale);
      g->yh.block(h * hs, j0, hs, nq).noalias() = Vw * Pm;
    }
    j0 = j1;
  }
  // x1 = LN1(x + proj(yh));  y = LN2(x1 + MLP(x1)), on this part's query columns
  const int n = qb - qa;
  const auto& at = blk.attention();
  at.proj_net().Forward(ps, g->yh.middleCols(qa, n), g->a.middleCols(qa, n));
  g->r1.middleCols(qa, n) = g->xq.middleCols(qa, n) + g->a.middleCols(qa, n);
  blk.ln1().Forward(ps, g->r1.middleCols(qa, n), &g->ln1[p], g->h1.middleCols(qa, n));
  blk.fc().Forward(ps, g->h1.middleCols(qa, n), g->fz.middleCols(qa, n));
  Gelu(g->fz.middleCols(qa, n), g->fh.middleCols(qa, n));
  blk.mlp_proj().Forward(ps, g->fh.middleCols(qa, n), g->m.middleCols(qa, n));
  g->r2.middleCols(qa, n) = g->h1.middleCols(qa, n) + g->m.middleCols(qa, n);
  blk.ln2().Forward(ps, g->r2.middleCols(qa, n), &g->ln2[p], g->out.middleCols(qa, n));
}

void AfdtPlanner::PlanIncremental(const float* obs) {
  const int G = int(groups_.size()), P = parts_, L = net_->config().blocks;
  auto run = [&](int n, auto&& f) {
    if (team_)
      team_->Run(n, f);
    else
      for (int i = 0; i < n; ++i) f(i);
  };
  run(G, [&](int g) { Prepare(groups_[g].get(), obs); });
  // block by block; within a block the env groups and the parts of their columns in parallel
  for (int l = 0; l < L; ++l) {
    run(G * P, [&](int t) { BlockKeys(groups_[t / P].get(), l, t % P); });
    run(G * P, [&](int t) { BlockRest(groups_[t / P].get(), l, t % P); });
    for (auto& g : groups_) std::swap(g->in, g->out);  // next block's input, as packed
  }
  // head at the last token of every env (the last block's packed output)
  const nn::ParamStore<float>& ps = net_->params();
  for (auto& gp : groups_) {
    Group* g = gp.get();
    const int ne = g->e1 - g->e0;
    net_->predict_state().Forward(ps, g->in.leftCols(ne), g->pred);
    pred_.middleCols(g->e0, ne) = g->pred;
  }
}

void AfdtPlanner::PlanGroupFull(Group* g, const float* obs) {
  const AfdtNet<float>& net = *net_;
  const AfdtConfig& c = net.config();
  const int D = c.state_dim, K = c.context_len;
  for (int e = g->e0; e < g->e1; ++e) {
    const int64_t t = step_[e];
    const int S = int(std::min<int64_t>(t + 1, K));
    const int64_t begin = t + 1 - S;
    // window history: slide by one step, then write step t at position S-1
    if (begin != start_[e]) {
      ShiftLeft(&hist_s_, e * K, e * K + 1, K - 1);
      ShiftLeft(&hist_r_, e * K, e * K + 1, K - 1);
      std::copy(hist_t_.begin() + e * K + 1, hist_t_.begin() + (e + 1) * K,
                hist_t_.begin() + e * K);
      start_[e] = begin;
    }
    for (int d = 0; d < D; ++d)
      hist_s_(d, e * K + S - 1) = (obs[e * D + d] - stats_.state_mean[d]) / stats_.state_std[d];
    hist_r_(0, e * K + S - 1) = float(rtg_[e]);
    hist_t_[e * K + S - 1] = int32_t(std::min<int64_t>(t, c.max_timestep - 1));
    planned_[e] = 1;
    // recompute the whole window (B = 1, S steps, eval mode) and read the last step
    AfdtCache<float>& fc = g->full[S - 1];
    net.Forward(net.params(), hist_s_.middleCols(e * K, S), hist_r_.middleCols(e * K, S),
                hist_t_.data() + e * K, /*training=*/false, g->rng, &fc);
    pred_.col(e) = fc.pred.col(S - 1);
  }
}

}  // namespace afb::planners
