#include "algos/planners/aftt_planner.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <unsupported/Eigen/SpecialFunctions>

#include "core/error.h"

namespace afb::planners {

using nn::Mat;

namespace {
constexpr int kMaxBins = 1024;  // sampling workspace on the stack
constexpr int kMaxRuns = 64;    // key runs of a column: the prefix, H - 1 ancestors, its own
// attention works on 16 keys or channels at a time; key matrices have kPad spare rows and value
// matrices one spare column, so a piece may read past the end
constexpr int kPad = 16;
using Vec16 = Eigen::Array<float, kPad, 1>;
using CMap16 = Eigen::Map<const Vec16>;
constexpr int kJoint = 4;      // columns sharing a prefix that read its keys and values together
constexpr int kMaxPieces = 8;  // 16-channel pieces of the hidden state on the all-heads path

// f(std::integral_constant<int, n>) for n in 1..kJoint (so accumulators stay in registers)
template <typename F>
void WithCount(int n, F&& f) {
  switch (n) {
    case 1:
      f(std::integral_constant<int, 1>{});
      break;
    case 2:
      f(std::integral_constant<int, 2>{});
      break;
    case 3:
      f(std::integral_constant<int, 3>{});
      break;
    default:
      f(std::integral_constant<int, 4>{});
      break;
  }
}

// s_j[i] = k_i . q_j for NC columns j over `len` keys: key i's dimension d at k0[d * ld + i].
// 16 keys at a time; reads up to kPad - 1 keys past the run.
template <int NC>
void PrefixScores(const float* k0, int64_t ld, int len, int hs, const float* const* q,
                  float* const* s) {
  int i0 = 0;
  // two pieces of 16 keys at a time while both hold keys (the same sums, interleaved)
  for (; i0 + kPad < len; i0 += 2 * kPad) {
    Vec16 acc[NC], bcc[NC];
    for (int j = 0; j < NC; ++j) {
      acc[j].setZero();
      bcc[j].setZero();
    }
    for (int d = 0; d < hs; ++d) {
      const Vec16 k = CMap16(k0 + d * ld + i0);
      const Vec16 k2 = CMap16(k0 + d * ld + i0 + kPad);
      for (int j = 0; j < NC; ++j) {
        acc[j] += q[j][d] * k;
        bcc[j] += q[j][d] * k2;
      }
    }
    const int m = std::min(kPad, len - i0 - kPad);
    for (int j = 0; j < NC; ++j) {
      std::copy(acc[j].data(), acc[j].data() + kPad, s[j] + i0);
      std::copy(bcc[j].data(), bcc[j].data() + m, s[j] + i0 + kPad);
    }
  }
  for (; i0 < len; i0 += kPad) {
    Vec16 acc[NC];
    for (int j = 0; j < NC; ++j) acc[j].setZero();
    for (int d = 0; d < hs; ++d) {
      const Vec16 k = CMap16(k0 + d * ld + i0);
      for (int j = 0; j < NC; ++j) acc[j] += q[j][d] * k;
    }
    const int m = std::min(kPad, len - i0);
    for (int j = 0; j < NC; ++j) std::copy(acc[j].data(), acc[j].data() + m, s[j] + i0);
  }
}

// acc_j += sum_i p_j[i] v_i for NC columns j over `len` values: value i's 16 channels at
// v0 + i * ld.
template <int NC>
void PrefixValues(const float* v0, int64_t ld, int len, const float* const* p, Vec16* acc) {
  Vec16 a[NC];
  for (int j = 0; j < NC; ++j) a[j] = acc[j];
  for (int i = 0; i < len; ++i) {
    const Vec16 v = CMap16(v0 + i * ld);
    for (int j = 0; j < NC; ++j) a[j] += p[j][i] * v;
  }
  for (int j = 0; j < NC; ++j) acc[j] = a[j];
}

// PrefixValues for two 16-channel pieces at once (channels at v0 and v0 + 16).
template <int NC>
void PrefixValuesPair(const float* v0, int64_t ld, int len, const float* const* p, Vec16* acc,
                      Vec16* acc2) {
  Vec16 a[NC], b[NC];
  for (int j = 0; j < NC; ++j) {
    a[j] = acc[j];
    b[j] = acc2[j];
  }
  for (int i = 0; i < len; ++i) {
    const Vec16 v = CMap16(v0 + i * ld);
    const Vec16 v2 = CMap16(v0 + i * ld + kPad);
    for (int j = 0; j < NC; ++j) {
      a[j] += p[j][i] * v;
      b[j] += p[j][i] * v2;
    }
  }
  for (int j = 0; j < NC; ++j) {
    acc[j] = a[j];
    acc2[j] = b[j];
  }
}

// Scores of the 16 keys at k0 (key i's dimension d at k0[d * ld + i]) for query q over hs
// dimensions, as four partial sums over d % 4, into s[0..m).
inline void ChunkPiece(const float* k0, int64_t ld, int hs, const float* q, float* s, int m) {
  Vec16 acc[4] = {Vec16::Zero(), Vec16::Zero(), Vec16::Zero(), Vec16::Zero()};
  int d = 0;
  for (; d + 4 <= hs; d += 4)
    for (int u = 0; u < 4; ++u) acc[u] += q[d + u] * CMap16(k0 + (d + u) * ld);
  for (; d < hs; ++d) acc[0] += q[d] * CMap16(k0 + d * ld);
  acc[0] = (acc[0] + acc[1]) + (acc[2] + acc[3]);
  std::copy(acc[0].data(), acc[0].data() + m, s);
}

// ChunkPiece for two pieces at once (keys i0 and i0 + 16; the same sums, interleaved).
inline void ChunkPiecePair(const float* k0, int64_t ld, int hs, const float* q, float* s, int m2) {
  Vec16 a[4] = {Vec16::Zero(), Vec16::Zero(), Vec16::Zero(), Vec16::Zero()};
  Vec16 b[4] = {Vec16::Zero(), Vec16::Zero(), Vec16::Zero(), Vec16::Zero()};
  int d = 0;
  for (; d + 4 <= hs; d += 4)
    for (int u = 0; u < 4; ++u) {
      a[u] += q[d + u] * CMap16(k0 + (d + u) * ld);
      b[u] += q[d + u] * CMap16(k0 + (d + u) * ld + kPad);
    }
  for (; d < hs; ++d) {
    a[0] += q[d] * CMap16(k0 + d * ld);
    b[0] += q[d] * CMap16(k0 + d * ld + kPad);
  }
  a[0] = (a[0] + a[1]) + (a[2] + a[3]);
  b[0] = (b[0] + b[1]) + (b[2] + b[3]);
  std::copy(a[0].data(), a[0].data() + kPad, s);
  std::copy(b[0].data(), b[0].data() + m2, s + kPad);
}

// Chunk values of one column over all P 16-channel pieces of its C = 16 P channels at once:
// acc[p] (even keys of each run) and acc2[p] (odd keys) += prob[p][o + i] * v_i[16 p ...],
// value i of a run at v + i * ld. prob[p]: the probabilities of piece p's head.
template <int P>
void ChunkValuesAll(const float* const* v, const int* len, const int* off, int nr, int64_t ld,
                    const float* const* prob, Vec16* acc) {
  Vec16 a[P], b[P];
  for (int p = 0; p < P; ++p) {
    a[p] = acc[p];
    b[p].setZero();
  }
  for (int r = 0; r < nr; ++r) {
    const float* v0 = v[r];
    const int o = off[r], n = len[r];
    int i = 0;
    for (; i + 2 <= n; i += 2)
      for (int p = 0; p < P; ++p) {
        a[p] += prob[p][o + i] * CMap16(v0 + i * ld + p * kPad);
        b[p] += prob[p][o + i + 1] * CMap16(v0 + (i + 1) * ld + p * kPad);
      }
    if (i < n)
      for (int p = 0; p < P; ++p) a[p] += prob[p][o + i] * CMap16(v0 + i * ld + p * kPad);
  }
  for (int p = 0; p < P; ++p) acc[p] = a[p] + b[p];
}
}  // namespace

// One column of an incremental feed: where its keys live and where its own key goes.
struct TtPlanner::Col {
  int env = 0;
  int pos = 0;      // position in the window (position embedding)
  int pre_len = 0;  // prefix keys 0..pre_len-1 (value positions hidden)
  int levels = 0;   // ancestor chunks at levels 0..levels-1, found through anc_[cur_]
  int beam = -1;    // global beam index whose ancestry is used
  int level = -1;   // own chunk level (-1: none)
  int cand = 0;     // own global candidate index
  int chk_len = 0;  // own chunk keys visible (including this token when written)
  int write = 0;    // 0: none, 1: prefix slot `pos`, 2: own chunk slot chk_len - 1
  int type = 0;     // token type of the fed token (embedding block)
};

// Workspace of one thread: envs [e0, e1) for the prefix, candidates [c0, c1) for the beams.
struct TtPlanner::Group {
  int e0 = 0, e1 = 0, c0 = 0, c1 = 0;
  std::vector<Col> cols;
  std::vector<int32_t> tok;
  std::vector<int32_t> ids;           // active envs (prefix) or candidates (beams) of this call
  Mat<float> x, h1, y, a, h2, m2, z;  // (C x W)
  Mat<float> qkv;                     // (3C x W) queries, new keys, new values
  Mat<float> f;                       // (4C x W)
  Mat<float> logits;                  // (V x W)
  nn::LayerNormCache<float> ln1, ln2, lnf;
  // per head (PM + H*KC x kJoint): attention scores / probabilities of a few columns (each its
  // own allocation, so a column's alignment is the same for every head)
  std::vector<Mat<float>> scores;
};

TtPlanner::TtPlanner(std::shared_ptr<const TtNet<float>> net, Discretizer disc,
                     std::vector<float> state_std, const TtPlannerOptions& options)
    : net_(std::move(net)),
      disc_(std::move(disc)),
      state_std_(std::move(state_std)),
      options_(options) {
  AFB_CHECK(net_ != nullptr, "TtPlanner: no network");
  const TtConfig& c = net_->config();
  D_ = c.state_dim;
  M_ = c.transition_dim();
  V_ = c.bins;
  C_ = c.hidden;
  L_ = c.layers;
  KC_ = D_ + 1;
  AFB_CHECK(disc_.dims() == M_ && disc_.bins() == V_,
            "TtPlanner: discretiser has {} dims x {} bins, the model {} x {}", disc_.dims(),
            disc_.bins(), M_, V_);
  AFB_CHECK_EQ(int64_t(state_std_.size()), int64_t{D_}, "TtPlanner: state_std size");
  AFB_CHECK(V_ <= kMaxBins, "TtPlanner: {} bins, at most {}", V_, kMaxBins);
  const TtPlannerOptions& o = options_;
  o.search.Validate();
  AFB_CHECK(o.top_k_reward >= 1 && o.temperature > 0,
            "TtPlanner: top-k {} must be >= 1 and temperature {} > 0", o.top_k_reward,
            o.temperature);
  AFB_CHECK_GE(o.threads, 1, "TtPlanner threads");
  AFB_CHECK_GE(o.groups, 0, "TtPlanner groups");
  B_ = o.search.beam_width;
  E_ = o.search.expansion;
  BE_ = B_ * E_;
  H_ = o.search.horizon;
  CX_ = o.search.context_transitions < 0 ? c.context_len - 1 - H_ : o.search.context_transitions;
  AFB_CHECK(CX_ >= 0 && CX_ + H_ + 1 <= c.context_len,
            "TtPlanner: {} context transitions + horizon {} + 1 exceed the model's window of {} "
            "transitions",
            CX_, H_, c.context_len);
  PM_ = (CX_ + 1) * M_;
  AFB_CHECK(H_ + 1 <= kMaxRuns, "TtPlanner: horizon {} exceeds {}", H_, kMaxRuns - 1);
  // the products' weights, packed once in the chosen format
  const nn::ParamStore<float>& ps = net_->params();
  w_.resize(L_);
  Mat<float> qkv(3 * C_, C_), qkv_b(3 * C_, 1);
  for (int l = 0; l < L_; ++l) {
    const auto& b = net_->blocks()[l];
    int r = 0;
    for (const auto* lin : {&b.q, &b.k, &b.v}) {
      qkv.middleRows(r, C_) = ps.Param(lin->weight());
      qkv_b.middleRows(r, C_) = ps.Param(lin->bias());
      r += C_;
    }
    w_[l].qkv.Pack(qkv, qkv_b.data(), o.search.weights);
    auto pack = [&](nn::PackedMatrix* p, const nn::Linear<float>& lin) {
      p->Pack(ps.Param(lin.weight()), ps.Param(lin.bias()).data(), o.search.weights);
    };
    pack(&w_[l].proj, b.proj);
    pack(&w_[l].fc, b.fc);
    pack(&w_[l].fc2, b.fc2);
  }
  head_w_.resize(M_);
  for (int m = 0; m < M_; ++m)
    head_w_[m].Pack(ps.Param(net_->heads()[m].weight()), nullptr, o.search.weights);
  // attention bias per prefix position: value tokens are hidden
  key_bias_.setZero(PM_);
  key_vis_.setOnes(PM_);
  for (int i = 0; i < PM_; ++i)
    if (!TtNet<float>::KeyVisible(i, M_)) {
      key_bias_(i) = -1e30f;
      key_vis_(i) = 0;
    }
}

TtPlanner::~TtPlanner() = default;

void TtPlanner::Allocate(int num_envs) {
  AFB_CHECK_GE(num_envs, 1, "TtPlanner::Allocate num_envs");
  const int N = num_envs;
  N_ = N;
  n_past_.assign(N, 0);
  hist_.assign(size_t(M_) * std::max(CX_, 1) * N, 0);
  cur_state_.assign(size_t(D_) * N, 0);
  cur_value_.assign(N, 0);
  planned_.assign(N, 0);
  plan_count_.assign(N, 0);
  plan_age_.assign(N, 0);
  replan_.assign(N, 1);
  best_plan_.assign(size_t(H_) * M_ * N, 0);
  pre_tok_.assign(size_t(PM_) * N, 0);
  pre_len_.assign(N, 0);
  // each env's prefix keys start at a multiple of 16 rows in a column whose length is one too,
  // so the 16-key pieces are aligned loads
  PS_ = (PM_ + kPad - 1) / kPad * kPad;
  pre_k_.assign(L_, Mat<float>::Zero(int64_t{PS_} * N + kPad, C_));
  pre_v_.assign(L_, Mat<float>::Zero(C_, int64_t{PS_} * N + 1));
  env_logits_.setZero(V_, N);
  chk_k_.assign(H_,
                std::vector<Mat<float>>(L_, Mat<float>::Zero(KC_, int64_t{C_} * N * BE_ + kPad)));
  chk_v_.assign(H_, std::vector<Mat<float>>(L_, Mat<float>::Zero(C_, int64_t{KC_} * N * BE_ + 1)));
  cand_logits_.setZero(V_, int64_t{N} * BE_);
  cand_tok_.assign(size_t(M_) * N * BE_, 0);
  cand_ret_.assign(size_t(N) * BE_, 0);
  cand_score_.assign(size_t(N) * BE_, 0);
  for (int i = 0; i < 2; ++i) {
    beam_logits_[i].setZero(V_, int64_t{N} * B_);
    beam_tok_[i].assign(size_t(H_) * M_ * N * B_, 0);
    anc_[i].assign(size_t(H_) * N * B_, 0);
    beam_ret_[i].assign(size_t(N) * B_, 0);
  }
  beam_score_.assign(size_t(N) * B_, 0);
  order_.assign(BE_, 0);
  cur_ = 0;
  // groups: envs split for the prefix, candidates split for the beams; by default one per 64
  // candidates (a group's keys and values stay in cache between its tokens) and at least one
  // per thread. A column's arithmetic does not depend on its group: the products sum each
  // column alone, and joint attention sets start at fixed candidates.
  const int want =
      options_.groups > 0 ? options_.groups : std::max(options_.threads, (N * BE_ + 63) / 64);
  const int G = std::max(1, std::min(want, N * BE_));
  groups_.clear();
  for (int gi = 0; gi < G; ++gi) {
    auto g = std::make_unique<Group>();
    g->e0 = int(int64_t{N} * gi / G);
    g->e1 = int(int64_t{N} * (gi + 1) / G);
    g->c0 = int(int64_t{N} * BE_ * gi / G);
    g->c1 = int(int64_t{N} * BE_ * (gi + 1) / G);
    // columns: every prefix token of the group's envs (history + s_t), or its candidates
    const int W = std::max((g->e1 - g->e0) * (CX_ * M_ + D_), g->c1 - g->c0);
    g->cols.assign(W, Col{});
    g->tok.assign(W, 0);
    g->ids.assign(W, 0);
    for (Mat<float>* m : {&g->x, &g->h1, &g->y, &g->a, &g->h2, &g->m2, &g->z}) m->setZero(C_, W);
    g->qkv.setZero(3 * C_, W);
    g->f.setZero(4 * C_, W);
    g->logits.setZero(V_, W);
    g->ln1.Allocate(C_, W);
    g->ln2.Allocate(C_, W);
    g->lnf.Allocate(C_, W);
    g->scores.assign(net_->config().heads, Mat<float>::Zero(PM_ + H_ * KC_, kJoint));
    groups_.push_back(std::move(g));
  }
  const int threads = std::min(options_.threads, G);
  team_ = threads > 1 ? std::make_unique<nn::TaskTeam>(threads) : nullptr;
  std::vector<uint8_t> all(N, 1);
  Reset(all);
}

void TtPlanner::Reset(std::span<const uint8_t> env_mask) {
  AFB_CHECK_EQ(int64_t(env_mask.size()), int64_t{N_}, "TtPlanner::Reset mask size");
  for (int e = 0; e < N_; ++e)
    if (env_mask[e]) {
      n_past_[e] = 0;
      planned_[e] = 0;
      plan_age_[e] = std::numeric_limits<int32_t>::max() / 2;  // the next Plan searches
    }
}

void TtPlanner::Observe(const float* /*obs_next*/, const float* reward) {
  for (int e = 0; e < N_; ++e) {
    AFB_CHECK(planned_[e], "TtPlanner::Observe for env {} without a Plan", e);
    planned_[e] = 0;
    if (CX_ == 0) continue;
    // append (s_t, r_t, V_t) to the history, dropping the oldest when full
    int32_t* h = hist_.data() + size_t(e) * CX_ * M_;
    if (n_past_[e] == CX_) {
      std::copy(h + M_, h + CX_ * M_, h);
      --n_past_[e];
    }
    int32_t* t = h + n_past_[e] * M_;
    std::copy(cur_state_.begin() + size_t(e) * D_, cur_state_.begin() + size_t(e + 1) * D_, t);
    t[D_] = disc_.Encode(D_, reward[e]);
    t[D_ + 1] = cur_value_[e];
    ++n_past_[e];
  }
}

namespace {
constexpr uint32_t kTtStateTag = 0x41465454;  // "AFTT"
}  // namespace

void TtPlanner::SaveState(BinaryWriter& w) const {
  w.Put<uint32_t>(kTtStateTag);
  w.Put<int32_t>(N_);
  for (int v : {B_, E_, H_, CX_, M_}) w.Put<int32_t>(v);
  w.Put<uint64_t>(options_.seed);
  w.PutVector(n_past_);
  w.PutVector(hist_);
  w.PutVector(cur_state_);
  w.PutVector(cur_value_);
  w.PutVector(planned_);
  w.PutVector(plan_count_);
  w.Put<int32_t>(options_.search.replan_every);
  w.PutVector(plan_age_);
  w.PutVector(best_plan_);
}

void TtPlanner::LoadState(BinaryReader& r) {
  if (r.Get<uint32_t>() != kTtStateTag)
    Fail("{}: not an AFTT planner state (checkpoint from another planner?)", r.what());
  const int n = r.Get<int32_t>();
  if (n != N_)
    Fail("{}: planner state holds {} envs, this planner was allocated for {}", r.what(), n, N_);
  int shape[5];
  for (int& v : shape) v = r.Get<int32_t>();
  if (shape[0] != B_ || shape[1] != E_ || shape[2] != H_ || shape[3] != CX_ || shape[4] != M_)
    Fail(
        "{}: planner state is for beam {} x {}, horizon {}, context {}, {} tokens per transition; "
        "this planner has {} x {}, {}, {}, {}",
        r.what(), shape[0], shape[1], shape[2], shape[3], shape[4], B_, E_, H_, CX_, M_);
  const uint64_t seed = r.Get<uint64_t>();
  if (seed != options_.seed)
    Fail("{}: planner state was made with sampling seed {}, this planner has {}", r.what(), seed,
         options_.seed);
  auto get = [&](auto* v, const char* name) {
    const size_t want = v->size();
    r.GetVector(v, want);
    if (v->size() != want)
      Fail("{}: planner state {} has {} entries, expected {}", r.what(), name, v->size(), want);
  };
  get(&n_past_, "history lengths");
  get(&hist_, "history");
  get(&cur_state_, "current states");
  get(&cur_value_, "current values");
  get(&planned_, "plan flags");
  get(&plan_count_, "plan counters");
  const int replan = r.Get<int32_t>();
  if (replan != options_.search.replan_every)
    Fail("{}: planner state replans every {} steps, this planner every {}", r.what(), replan,
         options_.search.replan_every);
  get(&plan_age_, "plan ages");
  get(&best_plan_, "plans");
  for (int e = 0; e < N_; ++e)
    if (n_past_[e] < 0 || n_past_[e] > CX_) Fail("{}: corrupt planner state (history)", r.what());
}

std::vector<int32_t> TtPlanner::LastPrefix(int e) const {
  return std::vector<int32_t>(pre_tok_.begin() + size_t(e) * PM_,
                              pre_tok_.begin() + size_t(e) * PM_ + pre_len_[e]);
}

std::vector<int32_t> TtPlanner::LastBestPlan(int e) const {
  return std::vector<int32_t>(best_plan_.begin() + size_t(e) * H_ * M_,
                              best_plan_.begin() + size_t(e + 1) * H_ * M_);
}

// --- sampling ---------------------------------------------------------------------------------

uint64_t TtPlanner::DrawKey(int e, int h, int c, int k) const {
  const uint64_t env = SeedFor(options_.seed, uint64_t(e));
  const uint64_t plan = SeedFor(env, plan_count_[e]);
  return SeedFor(plan, (uint64_t(h) * uint64_t(BE_) + uint64_t(c)) * uint64_t(M_) + uint64_t(k));
}

// Top-k of the logits (ties: lower bin first), softmax with temperature, inverse-cdf draw.
int32_t TtPlanner::Sample(const float* logits, int top_k, uint64_t key, int /*e*/) const {
  const int k = std::min(top_k, V_);
  if (k == 1) return int32_t(std::max_element(logits, logits + V_) - logits);
  // the k best bins in order (larger logit first, then lower bin), by insertion: bins come in
  // ascending order, so an equal logit never passes one already kept
  int32_t ids[kMaxBins];
  int n = 0;
  for (int i = 0; i < V_; ++i) {
    const float v = logits[i];
    if (n == k && !(v > logits[ids[k - 1]])) continue;
    int p = n < k ? n++ : k - 1;
    for (; p > 0 && logits[ids[p - 1]] < v; --p) ids[p] = ids[p - 1];
    ids[p] = i;
  }
  const double mx = logits[ids[0]], inv_t = 1.0 / options_.temperature;
  double w[kMaxBins], sum = 0;
  for (int i = 0; i < k; ++i) sum += (w[i] = std::exp((logits[ids[i]] - mx) * inv_t));
  const double u = double(Mix64(key) >> 11) * 0x1.0p-53 * sum;
  double acc = 0;
  for (int i = 0; i < k; ++i) {
    acc += w[i];
    if (u < acc) return ids[i];
  }
  return ids[k - 1];
}

// E[x] over bin centres of dimension `dim` under softmax(logits) (no temperature, no top-k).
double TtPlanner::Expect(const float* logits, int dim) const {
  const float mx = *std::max_element(logits, logits + V_);
  double s = 0, ex = 0;
  for (int i = 0; i < V_; ++i) {
    const double p = std::exp(double(logits[i] - mx));
    s += p;
    ex += p * disc_.Centre(dim, i);
  }
  return ex / s;
}

// --- the incremental forward ---------------------------------------------------------------------

void TtPlanner::Feed(Group* g, int n, int n_head) {
  const TtNet<float>& net = *net_;
  const nn::ParamStore<float>& ps = net.params();
  const int C = C_, NH = net.config().heads, hs = C / NH, KC = KC_;
  const float scale = 1.0f / std::sqrt(float(hs));
  // whole 16-channel pieces per head, 2, 4 or 8 of them: values of all heads at once
  const int pieces = C / kPad;
  const bool wide = hs % kPad == 0 && (pieces == 2 || pieces == 4 || pieces == 8);
  const auto& anc = anc_[cur_];
  const int NB = N_ * B_;
  auto X = g->x.leftCols(n);
  // token + position embeddings
  const auto tab = ps.Param(net.tok_emb().weight());
  const auto pos = ps.Param(net.pos_emb());
  for (int j = 0; j < n; ++j)
    X.col(j) = tab.col(g->cols[j].type * V_ + g->tok[j]) + pos.col(g->cols[j].pos);
  for (int l = 0; l < L_; ++l) {
    const auto& blk = net.blocks()[l];
    const LayerWeights& w = w_[l];
    // h1 = LN1(x); q, k, v of the new tokens; keys/values into their slots
    blk.ln1.Forward(ps, X, &g->ln1, g->h1.leftCols(n));
    w.qkv.Apply(g->h1.leftCols(n), g->qkv.leftCols(n));
    for (int j = 0; j < n; ++j) {
      const Col& c = g->cols[j];
      const auto kn = g->qkv.col(j).segment(C, C), vn = g->qkv.col(j).segment(2 * C, C);
      if (c.write == 1) {
        pre_k_[l].row(int64_t{c.env} * PS_ + c.pos) = kn.transpose();
        pre_v_[l].col(int64_t{c.env} * PS_ + c.pos) = vn;
      } else if (c.write == 2) {
        chk_k_[c.level][l].block(c.chk_len - 1, int64_t{c.cand} * C, 1, C) = kn.transpose();
        chk_v_[c.level][l].col(int64_t{c.cand} * KC + c.chk_len - 1) = vn;
      }
    }
    // attention over each column's visible prefix, its ancestors' chunks and its own chunk
    // (runs of consecutive key slots). Up to kJoint columns sharing env and prefix length read
    // the prefix's keys and values once. The scores column a column uses sets their alignment,
    // and so the rounding of its softmax: candidate c of an env always uses column c % kJoint
    // (a set never spans a multiple of kJoint), so plans do not depend on how the candidates
    // are grouped; prefix columns (each of its own prefix length) use column 0.
    for (int a = 0; a < n;) {
      int b = a + 1;
      while (b < n && b - a < kJoint && g->cols[b].env == g->cols[a].env &&
             g->cols[b].pre_len == g->cols[a].pre_len && g->cols[b].cand % BE_ % kJoint != 0)
        ++b;
      const int nc = b - a, pl = g->cols[a].pre_len;
      const int64_t pslot = int64_t{g->cols[a].env} * PS_;
      const Mat<float>& Kp = pre_k_[l];
      const Mat<float>& Vp = pre_v_[l];
      // each column's chunk runs: (keys, values, first slot, length)
      struct Run {
        const float* k;  // key i's dimension d at k[d * KC + i]
        const Mat<float>* v;
        int64_t slot;
        int len;
      };
      Run runs[kJoint][kMaxRuns];
      int nr[kJoint], ns[kJoint];
      for (int jj = 0; jj < nc; ++jj) {
        const Col& c = g->cols[a + jj];
        nr[jj] = 0;
        ns[jj] = pl;
        for (int lv = 0; lv < c.levels; ++lv) {
          const int64_t cand = anc[size_t(lv) * NB + c.beam];
          runs[jj][nr[jj]++] = {chk_k_[lv][l].data() + cand * C * KC, &chk_v_[lv][l], cand * KC,
                                KC};
        }
        if (c.level >= 0 && c.chk_len > 0)
          runs[jj][nr[jj]++] = {chk_k_[c.level][l].data() + int64_t{c.cand} * C * KC,
                                &chk_v_[c.level][l], int64_t{c.cand} * KC, c.chk_len};
        for (int r = 0; r < nr[jj]; ++r) ns[jj] += runs[jj][r].len;
      }
      for (int hh = 0; hh < NH; ++hh) {
        const float* q[kJoint];
        float* sc[kJoint];  // (ns) scores, then probabilities
        for (int jj = 0; jj < nc; ++jj) {
          q[jj] = g->qkv.col(a + jj).data() + hh * hs;
          sc[jj] = g->scores[hh].col(g->cols[a + jj].cand % BE_ % kJoint).data();
        }
        // prefix scores s[i] = k_i . q, 16 keys at a time as sums of key-column pieces (the key
        // matrices have kPad spare rows, so the last piece may read past the run)
        const float* k0 = Kp.data() + int64_t{hh} * hs * Kp.outerStride() + pslot;
        WithCount(nc, [&](auto NC) { PrefixScores<NC()>(k0, Kp.outerStride(), pl, hs, q, sc); });
        // chunk scores, per column (four partial sums over d)
        for (int jj = 0; jj < nc; ++jj)
          for (int r = 0, o = pl; r < nr[jj]; o += runs[jj][r++].len) {
            const Run& run = runs[jj][r];
            const int64_t ld = KC;
            const float* k0 = run.k + int64_t{hh} * hs * ld;
            int i0 = 0;
            for (; i0 + kPad < run.len; i0 += 2 * kPad)
              ChunkPiecePair(k0 + i0, ld, hs, q[jj], sc[jj] + o + i0,
                             std::min(kPad, run.len - i0 - kPad));
            for (; i0 < run.len; i0 += kPad)
              ChunkPiece(k0 + i0, ld, hs, q[jj], sc[jj] + o + i0, std::min(kPad, run.len - i0));
          }
        // softmax (prefix value positions get -1e30 before the max and exactly 0 after exp)
        for (int jj = 0; jj < nc; ++jj) {
          auto sa = Eigen::Map<Eigen::ArrayXf>(sc[jj], ns[jj]);
          sa *= scale;
          sa.head(pl) += key_bias_.head(pl).array();
          const float mx = sa.maxCoeff();
          sa = (sa - mx).exp();
          sa.head(pl) *= key_vis_.head(pl).array();
          sa *= 1.0f / sa.sum();
        }
        if (wide) continue;  // values of every head at once, below
        // y = sum_i p_i v_i, 16 channels at a time (the value matrices have a spare column)
        for (int d0 = 0; d0 < hs; d0 += kPad) {
          Vec16 acc[kJoint], acc2[kJoint];
          for (int jj = 0; jj < nc; ++jj) {
            acc[jj].setZero();
            acc2[jj].setZero();
          }
          const float* v0 = Vp.data() + pslot * Vp.outerStride() + hh * hs + d0;
          WithCount(nc, [&](auto NC) { PrefixValues<NC()>(v0, Vp.outerStride(), pl, sc, acc); });
          for (int jj = 0; jj < nc; ++jj) {
            for (int r = 0, o = pl; r < nr[jj]; o += runs[jj][r++].len) {
              const Run& run = runs[jj][r];
              const int64_t ld = run.v->outerStride();
              const float* v0 = run.v->data() + run.slot * ld + hh * hs + d0;
              const float* p = sc[jj] + o;
              int i = 0;
              for (; i + 2 <= run.len; i += 2) {
                acc[jj] += p[i] * CMap16(v0 + i * ld);
                acc2[jj] += p[i + 1] * CMap16(v0 + (i + 1) * ld);
              }
              if (i < run.len) acc[jj] += p[i] * CMap16(v0 + i * ld);
            }
            acc[jj] += acc2[jj];
            const int m = std::min(kPad, hs - d0);
            std::copy(acc[jj].data(), acc[jj].data() + m, g->y.col(a + jj).data() + hh * hs + d0);
          }
        }
      }
      if (wide) {
        // y = sum_i p_i v_i for all heads: the prefix per 16-channel piece (columns jointly),
        // then each column's chunks over all pieces at once (the same sums, in the same order,
        // as the per-head path)
        const int P = C / kPad, per = hs / kPad;
        Vec16 acc[kJoint][kMaxPieces];
        for (int p = 0; p < P;) {
          const int hh = p / per, d0 = (p % per) * kPad;
          const float* sc[kJoint];
          Vec16 a0[kJoint], a1[kJoint];
          for (int jj = 0; jj < nc; ++jj) {
            sc[jj] = g->scores[hh].col(g->cols[a + jj].cand % BE_ % kJoint).data();
            a0[jj].setZero();
            a1[jj].setZero();
          }
          const float* v0 = Vp.data() + pslot * Vp.outerStride() + hh * hs + d0;
          if (p % per + 1 < per) {  // two pieces of the same head
            WithCount(
                nc, [&](auto NC) { PrefixValuesPair<NC()>(v0, Vp.outerStride(), pl, sc, a0, a1); });
            for (int jj = 0; jj < nc; ++jj) {
              acc[jj][p] = a0[jj];
              acc[jj][p + 1] = a1[jj];
            }
            p += 2;
          } else {
            WithCount(nc, [&](auto NC) { PrefixValues<NC()>(v0, Vp.outerStride(), pl, sc, a0); });
            for (int jj = 0; jj < nc; ++jj) acc[jj][p] = a0[jj];
            ++p;
          }
        }
        for (int jj = 0; jj < nc; ++jj) {
          const float* prob[kMaxPieces];
          for (int p = 0; p < P; ++p)
            prob[p] = g->scores[p / per].col(g->cols[a + jj].cand % BE_ % kJoint).data();
          const float* v[kMaxRuns];
          int len[kMaxRuns], off[kMaxRuns];
          for (int r = 0, o = pl; r < nr[jj]; o += runs[jj][r++].len) {
            const Run& run = runs[jj][r];
            v[r] = run.v->data() + run.slot * run.v->outerStride();
            len[r] = run.len;
            off[r] = o;
          }
          const int64_t ld = C;
          if (P == 8)
            ChunkValuesAll<8>(v, len, off, nr[jj], ld, prob, acc[jj]);
          else if (P == 4)
            ChunkValuesAll<4>(v, len, off, nr[jj], ld, prob, acc[jj]);
          else
            ChunkValuesAll<2>(v, len, off, nr[jj], ld, prob, acc[jj]);
          float* y = g->y.col(a + jj).data();
          for (int p = 0; p < P; ++p)
            std::copy(acc[jj][p].data(), acc[jj][p].data() + kPad, y + p * kPad);
        }
      }
      a = b;
    }
    // x += proj(y);  x += fc2(GELU(fc(LN2(x))))
    w.proj.Apply(g->y.leftCols(n), g->a.leftCols(n));
    X += g->a.leftCols(n);
    blk.ln2.Forward(ps, X, &g->ln2, g->h2.leftCols(n));
    w.fc.Apply(g->h2.leftCols(n), g->f.leftCols(n));
    auto F = g->f.leftCols(n).array();
    F = 0.5f * F * (1.0f + (F * float(M_SQRT1_2)).erf());
    w.fc2.Apply(g->f.leftCols(n), g->m2.leftCols(n));
    X += g->m2.leftCols(n);
  }
  // final LayerNorm and the head of the last columns' token type
  const int h0 = n - n_head, type = g->cols[n - 1].type;
  net.ln_f().Forward(ps, X.middleCols(h0, n_head), &g->lnf, g->z.leftCols(n_head));
  head_w_[type].Apply(g->z.leftCols(n_head), g->logits.leftCols(n_head));
}

// --- planning ------------------------------------------------------------------------------------

// A column feeding env e's prefix token at position pos (of token type `type`): it attends to
// the prefix up to itself and writes its key/value to prefix slot pos.
TtPlanner::Col TtPlanner::PrefixCol(int env, int pos, int type) {
  Col c;
  c.env = env;
  c.pos = pos;
  c.pre_len = pos + 1;
  c.write = 1;
  c.type = type;
  return c;
}

// Prefix of every env of the group: history + s_t in one feed, then r_t and V_t fed.
void TtPlanner::PrefixGroup(Group* g) {
  int ne = 0;  // active envs of the group, listed in g->ids
  for (int e = g->e0; e < g->e1; ++e)
    if (replan_[e]) g->ids[ne++] = e;
  if (ne == 0) return;
  // tokens of every env; each env's last state token goes at the end (its logits give r_t)
  int n = 0;
  for (int pass = 0; pass < 2; ++pass)
    for (int i = 0; i < ne; ++i) {
      const int e = g->ids[i], np = n_past_[e], P0 = np * M_ + D_;
      int32_t* pt = pre_tok_.data() + size_t(e) * PM_;
      if (pass == 0) {
        std::copy(hist_.begin() + size_t(e) * CX_ * M_, hist_.begin() + (size_t(e) * CX_ + np) * M_,
                  pt);
        std::copy(cur_state_.begin() + size_t(e) * D_, cur_state_.begin() + size_t(e + 1) * D_,
                  pt + np * M_);
      }
      for (int p = pass == 0 ? 0 : P0 - 1; p < (pass == 0 ? P0 - 1 : P0); ++p) {
        g->cols[n] = PrefixCol(e, p, p % M_);
        g->tok[n++] = pt[p];
      }
    }
  Feed(g, n, ne);  // history + s_t -> logits of r_t
  for (int i = 0; i < ne; ++i) {
    const int e = g->ids[i], P0 = n_past_[e] * M_ + D_;
    int32_t* pt = pre_tok_.data() + size_t(e) * PM_;
    pt[P0] = Sample(g->logits.col(i).data(), options_.top_k_reward, DrawKey(e, 0, 0, D_), e);
    g->cols[i] = PrefixCol(e, P0, D_);
    g->tok[i] = pt[P0];
  }
  Feed(g, ne, ne);  // r_t -> logits of V_t
  for (int i = 0; i < ne; ++i) {
    const int e = g->ids[i], P0 = n_past_[e] * M_ + D_;
    int32_t* pt = pre_tok_.data() + size_t(e) * PM_;
    pt[P0 + 1] =
        Sample(g->logits.col(i).data(), options_.top_k_reward, DrawKey(e, 0, 0, D_ + 1), e);
    cur_value_[e] = pt[P0 + 1];
    Col& c = g->cols[i];
    c.pos = P0 + 1;
    c.pre_len = P0 + 1;  // the value token attends to everything before it
    c.write = 0;
    c.type = D_ + 1;
    g->tok[i] = pt[P0 + 1];
  }
  Feed(g, ne, ne);  // V_t -> logits of s_{t+1}[0]
  for (int i = 0; i < ne; ++i) {
    const int e = g->ids[i];
    env_logits_.col(e) = g->logits.col(i);
    pre_len_[e] = (n_past_[e] + 1) * M_;
  }
}

// Step h (1-based) for the group's candidates: sample and feed the M tokens of a transition.
void TtPlanner::StepGroup(Group* g, int h) {
  int n = 0;  // candidates of active envs, listed in g->ids
  for (int gc = g->c0; gc < g->c1; ++gc)
    if (replan_[gc / BE_]) g->ids[n++] = gc;
  if (n == 0) return;
  const double gamma = options_.discount;
  const double gh1 = std::pow(gamma, h - 1), gh = std::pow(gamma, h);
  const auto& bl = beam_logits_[cur_];
  const auto& bret = beam_ret_[cur_];
  for (int j = 0; j < n; ++j) {
    const int gc = g->ids[j], e = gc / BE_, c = gc % BE_, parent = c / E_;
    Col& col = g->cols[j];
    col = Col{};
    col.env = e;
    col.pre_len = pre_len_[e];
    col.levels = h - 1;
    col.beam = e * B_ + parent;
    col.level = h - 1;
    col.cand = gc;
    cand_ret_[gc] = bret[size_t(e) * B_ + parent];
  }
  for (int k = 0; k < M_; ++k) {
    // sample token k of every candidate from its current logits
    for (int j = 0; j < n; ++j) {
      const int gc = g->ids[j], e = gc / BE_, c = gc % BE_;
      const float* lg = k == 0 ? bl.col(int64_t{e} * B_ + c / E_).data() : g->logits.col(j).data();
      const int top_k = k < D_ ? options_.search.top_k_state : options_.top_k_reward;
      const int32_t t = Sample(lg, top_k, DrawKey(e, h, c, k), e);
      cand_tok_[size_t(gc) * M_ + k] = t;
      g->tok[j] = t;
      if (k == D_) cand_ret_[gc] += gh1 * Expect(lg, D_);
      if (k == D_ + 1) cand_score_[gc] = cand_ret_[gc] + gh * Expect(lg, D_ + 1);
      Col& col = g->cols[j];
      col.pos = pre_len_[e] + (h - 1) * M_ + k;
      col.write = k < M_ - 1 ? 2 : 0;
      col.chk_len = k < M_ - 1 ? k + 1 : k;
      col.type = k;
    }
    if (k == M_ - 1 && h == H_) break;  // the last value is scored, not fed
    Feed(g, n, n);
    if (k == M_ - 1)
      for (int j = 0; j < n; ++j) cand_logits_.col(g->ids[j]) = g->logits.col(j);
  }
}

// Keeps env e's best B candidates of step h as the new beams.
void TtPlanner::Select(int e, int h) {
  const int nxt = 1 - cur_, NB = N_ * B_;
  for (int c = 0; c < BE_; ++c) order_[c] = c;
  const double* sc = cand_score_.data() + size_t(e) * BE_;
  std::partial_sort(order_.begin(), order_.begin() + B_, order_.end(), [&](int32_t a, int32_t b) {
    return sc[a] > sc[b] || (sc[a] == sc[b] && a < b);
  });
  const int HM = H_ * M_;
  for (int b = 0; b < B_; ++b) {
    const int c = order_[b], parent = c / E_, gc = e * BE_ + c;
    const int nb = e * B_ + b, pb = e * B_ + parent;
    beam_ret_[nxt][nb] = cand_ret_[gc];
    beam_score_[nb] = cand_score_[gc];
    // tokens: the parent's steps 1..h-1, then this candidate's transition
    std::copy(beam_tok_[cur_].begin() + size_t(pb) * HM,
              beam_tok_[cur_].begin() + size_t(pb) * HM + (h - 1) * M_,
              beam_tok_[nxt].begin() + size_t(nb) * HM);
    std::copy(cand_tok_.begin() + size_t(gc) * M_, cand_tok_.begin() + size_t(gc + 1) * M_,
              beam_tok_[nxt].begin() + size_t(nb) * HM + (h - 1) * M_);
    // ancestry: the parent's chunks, then this candidate's
    for (int lv = 0; lv < h - 1; ++lv)
      anc_[nxt][size_t(lv) * NB + nb] = anc_[cur_][size_t(lv) * NB + pb];
    anc_[nxt][size_t(h - 1) * NB + nb] = gc;
    if (h < H_) beam_logits_[nxt].col(nb) = cand_logits_.col(gc);
  }
}

void TtPlanner::Plan(const float* obs, float* goal) {
  AFB_CHECK(N_ > 0, "TtPlanner::Plan before Allocate");
  // current states into bins; which envs search (the others follow their last plan)
  bool any = false;
  for (int e = 0; e < N_; ++e) {
    for (int d = 0; d < D_; ++d) cur_state_[size_t(e) * D_ + d] = disc_.Encode(d, obs[e * D_ + d]);
    planned_[e] = 1;
    replan_[e] = plan_age_[e] >= std::min(options_.search.replan_every, H_);
    any = any || replan_[e];
  }
  auto run = [&](auto&& f) {
    if (team_)
      team_->Run(int(groups_.size()), f);
    else
      for (int g = 0; g < int(groups_.size()); ++g) f(g);
  };
  if (any) {
    // prefixes, then every beam starts from its env's prefix
    run([&](int g) { PrefixGroup(groups_[g].get()); });
    for (int e = 0; e < N_; ++e) {
      if (!replan_[e]) continue;
      for (int b = 0; b < B_; ++b) {
        beam_logits_[cur_].col(int64_t{e} * B_ + b) = env_logits_.col(e);
        beam_ret_[cur_][size_t(e) * B_ + b] = 0;
      }
    }
    // H steps of expansion, sampling and selection
    for (int h = 1; h <= H_; ++h) {
      run([&](int g) { StepGroup(groups_[g].get(), h); });
      for (int e = 0; e < N_; ++e)
        if (replan_[e]) Select(e, h);
      cur_ = 1 - cur_;  // (envs that did not search never read their beams)
    }
  }
  // goal: the next state of the env's best plan, decoded from bin centres
  const int HM = H_ * M_;
  for (int e = 0; e < N_; ++e) {
    int32_t* best = best_plan_.data() + size_t(e) * HM;
    if (replan_[e]) {
      const int32_t* t = beam_tok_[cur_].data() + size_t(e) * B_ * HM;
      std::copy(t, t + HM, best);
      plan_age_[e] = 0;
    } else {
      // the value token of the current transition: the plan's (values are never attended to)
      cur_value_[e] = best[(plan_age_[e] - 1) * M_ + D_ + 1];
    }
    const int32_t* s = best + plan_age_[e] * M_;
    for (int d = 0; d < D_; ++d) goal[e * D_ + d] = disc_.Centre(d, s[d]);
    ++plan_age_[e];
    ++plan_count_[e];
  }
}

}  // namespace afb::planners
