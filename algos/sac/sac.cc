#include "algos/sac/sac.h"

#include <fmt/format.h>

#include <cmath>

#include "algos/nn/serialize.h"
#include "core/binary_io.h"

namespace afb::sac {

using nn::CMatRef;
using nn::MatRef;

namespace {
constexpr char kCheckpointMagic[] = "AFBSACCK";
constexpr uint32_t kCheckpointVersion = 1;
constexpr char kPolicyMagic[] = "AFBSACPI";
constexpr uint32_t kPolicyVersion = 1;
// The actor backward is always split in this many tasks (whatever num_threads is).
constexpr int kActorParts = 2;
}  // namespace

const char* GuideModeName(GuideMode mode) {
  switch (mode) {
    case GuideMode::kNone:
      return "none";
    case GuideMode::kCritic:
      return "critic";
    case GuideMode::kRewardSum:
      return "reward-sum";
  }
  return "?";
}

void SacConfig::Validate() const {
  AFB_CHECK(obs_dim > 0 && act_dim > 0, "SAC dims: obs {} act {}", obs_dim, act_dim);
  AFB_CHECK(!hidden.empty(), "SAC needs at least one hidden layer");
  for (int h : hidden) AFB_CHECK_GT(h, 0, "SAC hidden size");
  AFB_CHECK(gamma >= 0 && gamma <= 1, "gamma {} not in [0, 1]", gamma);
  AFB_CHECK(tau > 0 && tau <= 1, "tau {} not in (0, 1]", tau);
  AFB_CHECK_GT(lr, 0.0, "learning rate");
  AFB_CHECK_GT(batch_size, 0, "batch size");
  AFB_CHECK_GT(buffer_size, int64_t{0}, "buffer size");
  AFB_CHECK_GE(num_threads, 1, "learner threads");
  AFB_CHECK(init == "torch" || init == "orthogonal", "init must be torch or orthogonal (got '{}')",
            init);
}

std::string SacConfig::Describe() const {
  std::string h;
  for (int x : hidden) h += (h.empty() ? "" : "-") + std::to_string(x);
  return fmt::format(
             "sac obs={} act={} hidden={} gamma={} tau={} lr={} eps={} batch={} buffer={} "
             "auto_entropy={} init_log_alpha={} target_entropy={} guide={} beta={}",
             obs_dim, act_dim, h, gamma, tau, lr, adam_eps, batch_size, buffer_size, auto_entropy,
             init_log_alpha, target_entropy, GuideModeName(guide), beta) +
         (init == "torch" ? "" : " init=" + init);  // old checkpoints keep their line
}

SacAgent::SacAgent(const SacConfig& config)
    : config_((config.Validate(), config)),
      buffer_(config.obs_dim, config.act_dim, config.buffer_size),
      rng_(SeedFor(config.seed, "sac/update")) {
  // Our parallelism is over networks; Eigen's own GEMM threads would make the summation order
  // depend on the thread count.
  Eigen::setNbThreads(1);
  team_ = std::make_unique<nn::TaskTeam>(config_.num_threads);
  target_entropy_ =
      config_.target_entropy != 0.0 ? float(config_.target_entropy) : -float(config_.act_dim);
  log_alpha_ = float(config_.init_log_alpha);
  Build();
  batch_.Allocate(config_.obs_dim, config_.act_dim, config_.batch_size);
  AllocateWork(config_.batch_size);
}

void SacAgent::Build() {
  const int O = config_.obs_dim, A = config_.act_dim;
  std::vector<int> actor_sizes = {O}, critic_sizes = {O + A};
  for (int h : config_.hidden) actor_sizes.push_back(h), critic_sizes.push_back(h);
  actor_sizes.push_back(2 * A);  // fused mean and log_std heads
  critic_sizes.push_back(1);
  // One layer definition per network kind; every store registers the same layout.
  actor_net_ = nn::Mlp<float>(&actor_ps_, "actor", actor_sizes, nn::Activation::kRelu);
  actor_ps_.Allocate();
  critic_net_ = nn::Mlp<float>(&critic_ps_[0], "qf", critic_sizes, nn::Activation::kRelu);
  critic_ps_[0].Allocate();
  for (nn::ParamStore<float>* ps : {&critic_ps_[1], &target_ps_[0], &target_ps_[1]}) {
    // registers the same parameter layout in *ps (the network object itself is not needed)
    nn::Mlp<float>(ps, "qf", critic_sizes, nn::Activation::kRelu);  // NOLINT(bugprone-unused-raii)
    ps->Allocate();
  }
  if (config_.guide == GuideMode::kCritic) {
    nn::Mlp<float>(&guide_ps_, "qf", critic_sizes,  // NOLINT(bugprone-unused-raii): as above
                   nn::Activation::kRelu);
    guide_ps_.Allocate();
  }
  // PyTorch default initialisation (or orthogonal), one stream for all networks
  Rng init(SeedFor(config_.seed, "sac/init"));
  if (config_.init == "orthogonal") {
    const double relu_gain = std::sqrt(2.0);
    actor_net_.InitOrthogonal(&actor_ps_, init, relu_gain, {A, A}, {5.0 / 3.0, 1.0});
    critic_net_.InitOrthogonal(&critic_ps_[0], init, relu_gain);
    critic_net_.InitOrthogonal(&critic_ps_[1], init, relu_gain);
    if (config_.guide == GuideMode::kCritic)
      critic_net_.InitOrthogonal(&guide_ps_, init, relu_gain);
  } else {
    actor_net_.Init(&actor_ps_, init);
    critic_net_.Init(&critic_ps_[0], init);
    critic_net_.Init(&critic_ps_[1], init);
    if (config_.guide == GuideMode::kCritic) critic_net_.Init(&guide_ps_, init);
  }
  target_ps_[0].CopyParamsFrom(critic_ps_[0]);
  target_ps_[1].CopyParamsFrom(critic_ps_[1]);
  // Adam (betas 0.9/0.999) for actor, each critic, the guide critic and log_alpha
  nn::AdamConfig adam;
  adam.lr = config_.lr;
  adam.eps = config_.adam_eps;
  actor_opt_ = nn::Adam<float>(adam, actor_ps_.size());
  critic_opt_[0] = nn::Adam<float>(adam, critic_ps_[0].size());
  critic_opt_[1] = nn::Adam<float>(adam, critic_ps_[1].size());
  if (config_.guide == GuideMode::kCritic) guide_opt_ = nn::Adam<float>(adam, guide_ps_.size());
  alpha_opt_ = nn::Adam<float>(adam, 1);
}

nn::ParamStore<float>& SacAgent::guide() {
  AFB_CHECK(config_.guide == GuideMode::kCritic, "this agent has no guide critic");
  return guide_ps_;
}

double SacAgent::alpha() const { return std::exp(log_alpha_); }

void SacAgent::AllocateWork(int B) {
  if (work_batch_ == B) return;
  const int O = config_.obs_dim, A = config_.act_dim;
  noise_pi_.resize(A, B);
  noise_next_.resize(A, B);
  for (ActorWork* w : {&pi_, &next_}) {
    actor_net_.AllocateCache(&w->mlp, B);
    w->head.resize(2 * A, B);
    w->dhead.resize(2 * A, B);
    w->dist.Allocate(A, B);
    w->logp.resize(1, B);
    w->dlogp.resize(1, B);
  }
  for (CriticWork* w : {&qw_[0], &qw_[1], &gw_}) {
    for (auto* c : {&w->on_batch, &w->on_pi, &w->on_next}) critic_net_.AllocateCache(c, B);
    for (MatF* m : {&w->q, &w->q_pi, &w->q_next, &w->dq}) m->resize(1, B);
    w->dx_pi.resize(O + A, B);
  }
  for (MatF* m : {&x_sa_, &x_pi_, &x_next_}) m->resize(O + A, B);
  y_.resize(1, B);
  work_batch_ = B;
}

template <typename F>
void SacAgent::Parallel(int n, F&& f) {
  // Tasks touch disjoint buffers; which thread runs a task does not change its arithmetic.
  team_->Run(n, f);
}

// a~ = tanh(mean + std * noise) and log pi(a~|obs) for obs (O x B), noise (A x B).
void SacAgent::ActorSample(const nn::ParamStore<float>& ps, CMatRef<float> obs,
                           CMatRef<float> noise, ActorWork* w) const {
  const int A = config_.act_dim;
  actor_net_.Forward(ps, obs, &w->mlp, w->head);
  nn::SquashedGaussianForward<float>(w->head.topRows(A), w->head.bottomRows(A), noise, &w->dist,
                                     w->logp);
}

void SacAgent::Act(CMatRef<float> obs, bool deterministic, Rng& rng, MatRef<float> actions) {
  const int A = config_.act_dim, N = int(obs.cols());
  AFB_CHECK(obs.rows() == config_.obs_dim && actions.rows() == A && actions.cols() == N,
            "Act: obs {}x{}, actions {}x{}; expected obs_dim {}, act_dim {}", obs.rows(),
            obs.cols(), actions.rows(), actions.cols(), config_.obs_dim, A);
  if (act_n_ != N) {
    actor_net_.AllocateCache(&act_mlp_, N);
    act_head_.resize(2 * A, N);
    act_noise_.resize(A, N);
    act_logp_.resize(1, N);
    act_dist_.Allocate(A, N);
    act_n_ = N;
  }
  actor_net_.Forward(actor_ps_, obs, &act_mlp_, act_head_);
  if (deterministic) {
    actions = act_head_.topRows(A).array().tanh().matrix();
    return;
  }
  for (Eigen::Index i = 0; i < act_noise_.size(); ++i) act_noise_.data()[i] = float(rng.Normal());
  nn::SquashedGaussianForward<float>(act_head_.topRows(A), act_head_.bottomRows(A), act_noise_,
                                     &act_dist_, act_logp_);
  actions = act_dist_.action;
}

SacStats SacAgent::TrainStep() {
  buffer_.Sample(rng_, &batch_);
  return Update(batch_);
}

SacStats SacAgent::Update(const SacBatch& batch) {
  AllocateWork(batch.size());
  for (MatF* m : {&noise_pi_, &noise_next_})
    for (Eigen::Index i = 0; i < m->size(); ++i) m->data()[i] = float(rng_.Normal());
  return UpdateWithNoise(batch, noise_pi_, noise_next_);
}

SacStats SacAgent::UpdateWithNoise(const SacBatch& batch, CMatRef<float> noise_pi,
                                   CMatRef<float> noise_next) {
  const int O = config_.obs_dim, A = config_.act_dim, B = batch.size();
  AFB_CHECK(batch.obs.rows() == O && batch.act.rows() == A && noise_pi.rows() == A &&
                noise_pi.cols() == B && noise_next.cols() == B,
            "Update: batch or noise shapes do not match the agent");
  AllocateWork(B);
  const bool guided = config_.guide == GuideMode::kCritic;
  const float inv_b = 1.0f / float(B);
  SacStats st;

  // 1. a~ ~ pi(.|s) and a' ~ pi(.|s'), in parallel (the actor is not updated until step 4)
  Parallel(2, [&](int i) {
    if (i == 0)
      ActorSample(actor_ps_, batch.obs, noise_pi, &pi_);
    else
      ActorSample(actor_ps_, batch.next_obs, noise_next, &next_);
  });

  //    entropy coefficient: loss = -mean(log_alpha * (logp + target_entropy)), pre-update alpha
  const float alpha = std::exp(log_alpha_);
  float logp_plus_target = 0;
  for (int n = 0; n < B; ++n) logp_plus_target += pi_.logp(0, n) + target_entropy_;
  logp_plus_target *= inv_b;
  st.alpha = alpha;
  st.logp_mean = pi_.logp.mean();
  if (config_.auto_entropy) {
    st.alpha_loss = -log_alpha_ * logp_plus_target;
    log_alpha_grad_ = -logp_plus_target;
    alpha_opt_.Step(&log_alpha_, &log_alpha_grad_, config_.lr);
  }

  // 2. work that does not depend on the critic target: target critics on (s', a'), critics on
  //    (s, a), and the whole guide-critic step (its target is r_g): MSE(Q_g(s, a), r_g), Adam,
  //    then Q_g(s, a~) and its gradient wrt a~. The guide task goes first: it is the longest.
  x_sa_.topRows(O) = batch.obs;
  x_sa_.bottomRows(A) = batch.act;
  x_next_.topRows(O) = batch.next_obs;
  x_next_.bottomRows(A) = next_.dist.action;
  x_pi_.topRows(O) = batch.obs;
  x_pi_.bottomRows(A) = pi_.dist.action;
  const float gamma = float(config_.gamma), beta = float(config_.beta);
  // One critic step on (x_sa_, target) with MSE scale `scale`, then Q(s, a~) and
  // d(-coef Q)/da~ into w.dx_pi (input gradient only). Returns the MSE.
  auto critic_step = [&](nn::ParamStore<float>& ps, nn::Adam<float>& opt, CriticWork& w,
                         const MatF& target, float scale, float coef) {
    w.dq.setZero();
    const double mse = nn::MseLoss<float>(w.q, target, w.dq, scale);
    critic_net_.Backward(ps, x_sa_, &w.on_batch, w.dq, nn::NoInputGrad<float>(), &ps,
                         /*overwrite_grads=*/true);
    opt.Step(&ps);
    critic_net_.Forward(ps, x_pi_, &w.on_pi, w.q_pi);
    w.dq.setConstant(-coef * inv_b);
    w.dx_pi.setZero();
    critic_net_.Backward(ps, x_pi_, &w.on_pi, w.dq, w.dx_pi, nullptr);
    return mse;
  };
  double mse[3] = {0, 0, 0};
  const int first_task = guided ? 0 : 1;
  Parallel(5 - first_task, [&](int t) {
    const int i = t + first_task;
    if (i == 0) {
      critic_net_.Forward(guide_ps_, x_sa_, &gw_.on_batch, gw_.q);
      mse[2] = critic_step(guide_ps_, guide_opt_, gw_, batch.r_g, 1.0f, beta);
    } else if (i < 3) {
      critic_net_.Forward(target_ps_[i - 1], x_next_, &qw_[i - 1].on_next, qw_[i - 1].q_next);
    } else {
      critic_net_.Forward(critic_ps_[i - 3], x_sa_, &qw_[i - 3].on_batch, qw_[i - 3].q);
    }
  });

  //    y = r + (1 - terminated) * gamma * (min_j Qbar_j(s', a') - alpha * logp(a'|s'))
  for (int n = 0; n < B; ++n) {
    float r = batch.reward(0, n);
    if (config_.guide == GuideMode::kRewardSum) r = r + beta * batch.r_g(0, n);
    const float next_q =
        std::min(qw_[0].q_next(0, n), qw_[1].q_next(0, n)) - alpha * next_.logp(0, n);
    y_(0, n) = r + (1.0f - batch.terminated(0, n)) * gamma * next_q;
  }

  // 3. critic steps: loss = 0.5 sum_j MSE(Q_j(s, a), y). Then each updated critic evaluates
  //    (s, a~) and back-propagates the actor loss to a~ as if it were the minimum for every
  //    sample (columns are independent, so selecting the argmin column afterwards gives
  //    exactly the gradient of min_j; no barrier between the critics).
  Parallel(2, [&](int j) {
    mse[j] = critic_step(critic_ps_[j], critic_opt_[j], qw_[j], y_, 0.5f, 1.0f);
  });
  st.critic_loss = 0.5 * (mse[0] + mse[1]);
  st.q_mean = 0.5 * (qw_[0].q.mean() + qw_[1].q.mean());
  if (guided) {
    st.guide_loss = mse[2];
    st.guide_q_mean = gw_.q.mean();
  }

  // 4. actor: loss = mean(alpha logp - [min_j Q_j(s, a~) + beta Q_g(s, a~)])
  //    dL/da~ = column of the argmin critic (+ the guide's); dL/dlogp = alpha / B
  MatF& da = qw_[0].dx_pi;  // rows [O, O + A) become dL/da~
  double actor_loss = 0;
  for (int n = 0; n < B; ++n) {
    const bool first = qw_[0].q_pi(0, n) <= qw_[1].q_pi(0, n);  // torch.min: first on ties
    float q = first ? qw_[0].q_pi(0, n) : qw_[1].q_pi(0, n);
    if (guided) q += beta * gw_.q_pi(0, n);
    actor_loss += alpha * pi_.logp(0, n) - q;
    if (!first) da.col(n).tail(A) = qw_[1].dx_pi.col(n).tail(A);
    if (guided) da.col(n).tail(A) += gw_.dx_pi.col(n).tail(A);
    pi_.dlogp(0, n) = alpha * inv_b;
  }
  st.actor_loss = actor_loss / B;
  //    back through the squashed Gaussian and the actor; Adam step
  pi_.dhead.setZero();
  nn::SquashedGaussianBackward<float>(pi_.dist, pi_.dlogp, da.bottomRows(A), pi_.dhead.topRows(A),
                                      pi_.dhead.bottomRows(A));
  //    (in kActorParts fixed tasks per layer, so the two threads share the actor too)
  actor_net_.BackwardSplit(actor_ps_, batch.obs, &pi_.mlp, pi_.dhead, &actor_ps_, kActorParts,
                           [this](int n, auto&& f) { team_->Run(n, f); });
  actor_opt_.Step(&actor_ps_);

  // 5. Polyak averaging of the target critics
  Parallel(2, [&](int j) { nn::PolyakUpdate(critic_ps_[j], config_.tau, &target_ps_[j]); });
  ++num_updates_;
  return st;
}

int64_t SacAgent::UpdateMacs() const {
  const int64_t B = config_.batch_size;
  const int64_t ma = actor_net_.MacsPerSample(), mc = critic_net_.MacsPerSample();
  const int64_t a_first = int64_t{config_.obs_dim} * config_.hidden[0];
  const int64_t c_first = int64_t{config_.obs_dim + config_.act_dim} * config_.hidden[0];
  int64_t macs = 2 * ma + (2 * ma - a_first);  // actor: two forwards, one backward (no dx)
  macs += 2 * (6 * mc - c_first);  // per critic: 3 forwards, backward (no dx), dx-only backward
  if (config_.guide == GuideMode::kCritic) macs += 5 * mc - c_first;
  return B * macs;
}

// --- checkpoints ---------------------------------------------------------------------------

std::string SacAgent::CheckpointConfig() const { return config_.Describe(); }

uint64_t SacAgent::StateHash() const {
  BinaryWriter w;
  for (const auto* ps :
       {&actor_ps_, &critic_ps_[0], &critic_ps_[1], &target_ps_[0], &target_ps_[1]})
    w.PutBytes(ps->params(), sizeof(float) * ps->size());
  if (config_.guide == GuideMode::kCritic)
    w.PutBytes(guide_ps_.params(), sizeof(float) * guide_ps_.size());
  for (const auto* opt : {&actor_opt_, &critic_opt_[0], &critic_opt_[1], &guide_opt_, &alpha_opt_})
    opt->Save(&w);
  w.Put(log_alpha_);
  w.Put(rng_.state());
  w.Put(num_updates_);
  return Checksum64(w.bytes().data(), w.bytes().size());
}

void SacAgent::Save(const std::string& path, bool with_buffer) const {
  BinaryWriter w;
  w.PutString(CheckpointConfig());
  w.Put<int64_t>(num_updates_);
  w.Put<float>(log_alpha_);
  w.Put(rng_.state());
  nn::WriteParams(actor_ps_, &w);
  for (int j = 0; j < 2; ++j) nn::WriteParams(critic_ps_[j], &w);
  for (int j = 0; j < 2; ++j) nn::WriteParams(target_ps_[j], &w);
  if (config_.guide == GuideMode::kCritic) nn::WriteParams(guide_ps_, &w);
  actor_opt_.Save(&w);
  critic_opt_[0].Save(&w);
  critic_opt_[1].Save(&w);
  if (config_.guide == GuideMode::kCritic) guide_opt_.Save(&w);
  alpha_opt_.Save(&w);
  w.Put<uint8_t>(with_buffer);
  if (with_buffer) buffer_.Save(&w);
  SaveBinaryFile(path, std::string_view(kCheckpointMagic, 8), kCheckpointVersion, w.bytes());
}

void SacAgent::VerifyCheckpoint(const std::string& path) {
  LoadBinaryFile(path, std::string_view(kCheckpointMagic, 8), kCheckpointVersion, "SAC checkpoint");
}

void SacAgent::Load(const std::string& path) {
  const std::string payload = LoadBinaryFile(path, std::string_view(kCheckpointMagic, 8),
                                             kCheckpointVersion, "SAC checkpoint");
  BinaryReader r(payload, path);
  const std::string stored = r.GetString();
  if (stored != CheckpointConfig())
    Fail("{}: checkpoint is for\n  {}\nbut this agent is\n  {}", path, stored, CheckpointConfig());
  num_updates_ = r.Get<int64_t>();
  log_alpha_ = r.Get<float>();
  rng_.set_state(r.Get<Rng::State>());
  nn::ReadParams(&r, &actor_ps_);
  for (int j = 0; j < 2; ++j) nn::ReadParams(&r, &critic_ps_[j]);
  for (int j = 0; j < 2; ++j) nn::ReadParams(&r, &target_ps_[j]);
  if (config_.guide == GuideMode::kCritic) nn::ReadParams(&r, &guide_ps_);
  actor_opt_.Load(&r);
  critic_opt_[0].Load(&r);
  critic_opt_[1].Load(&r);
  if (config_.guide == GuideMode::kCritic) guide_opt_.Load(&r);
  alpha_opt_.Load(&r);
  if (r.Get<uint8_t>()) buffer_.Load(&r);
  if (r.Remaining()) Fail("{}: {} unexpected trailing bytes", path, r.Remaining());
}

void SacAgent::SavePolicy(const std::string& path) const {
  BinaryWriter w;
  w.PutString(fmt::format("sac-policy obs={} act={}", config_.obs_dim, config_.act_dim));
  nn::WriteParams(actor_ps_, &w);
  SaveBinaryFile(path, std::string_view(kPolicyMagic, 8), kPolicyVersion, w.bytes());
}

void SacAgent::LoadPolicy(const std::string& path) {
  const std::string payload =
      LoadBinaryFile(path, std::string_view(kPolicyMagic, 8), kPolicyVersion, "SAC policy");
  BinaryReader r(payload, path);
  const std::string stored = r.GetString();
  const std::string want =
      fmt::format("sac-policy obs={} act={}", config_.obs_dim, config_.act_dim);
  if (stored != want) Fail("{}: policy is '{}', this agent is '{}'", path, stored, want);
  nn::ReadParams(&r, &actor_ps_);
}

}  // namespace afb::sac
