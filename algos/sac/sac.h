// Soft Actor-Critic with SB3 v1.3.0 defaults (facts.md §5) and AF-Guide's guiding critic
// (facts.md §1.10). One agent = actor, twin critics + Polyak targets, optional guide critic Q_g,
// entropy coefficient, their Adam states, the replay buffer and the update RNG.
//
// The method switch is a config value (GuideMode), not a class hierarchy:
//   kNone       plain SAC: actor maximises min_j Q_e,j
//   kCritic     AF-Guide: Q_g fit to r_g by MSE (gamma 0, no target); actor maximises
//               min_j Q_e,j + beta * Q_g
//   kRewardSum  AF-Guide[SAC]: Q_e learns from r_e + beta * r_g; actor maximises min_j Q_e,j
//
// Threads: the learner's work is split over whole networks (actor on s and on s', each critic,
// the guide critic) run by an nn::TaskTeam; each network's GEMMs run single-threaded, so
// results are bitwise identical for any num_threads. The constructor sets
// Eigen::setNbThreads(1) for that reason (Eigen's own GEMM threads would change the summation
// order with the thread count).
//
// Differences from SB3 v1.3.0 / AF-Guide's code (none changes the math of an update):
// - the actor's mean and log_std heads are one fused Linear (rows [0, A) and [A, 2A));
// - reparameterisation noise and replay indices come from afb::Rng (seeded), not torch's RNG;
// - the actor loss back-propagates into the critics for dL/da~ only (SB3 also forms critic
//   weight gradients there and then zeroes them);
// - Q_g's step runs beside the target-critic forwards, i.e. before Q_e's step (AF-Guide runs
//   it after); the two steps share no data, so the results are the same;
// - time-limit endings bootstrap from the real final observation (facts.md Part A);
// - ties in min_j Q_j pick critic 0 (torch.min's first index).
// Stats names (SacStats): actor_loss, critic_loss, alpha_loss, alpha, q_mean, logp_mean,
// guide_loss, guide_q_mean.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "algos/nn/losses.h"
#include "algos/nn/mlp.h"
#include "algos/nn/optim.h"
#include "algos/nn/task_team.h"
#include "algos/sac/replay_buffer.h"

namespace afb::sac {

enum class GuideMode { kNone, kCritic, kRewardSum };

struct SacConfig {
  int obs_dim = 0;
  int act_dim = 0;
  std::vector<int> hidden = {256, 256};  // actor and each critic, ReLU
  double gamma = 0.99;
  double tau = 0.005;  // Polyak, every gradient step
  double lr = 3e-4;    // actor, critics, guide critic, log_alpha
  double adam_eps = 1e-8;
  int batch_size = 256;
  int64_t buffer_size = 1000000;
  bool auto_entropy = true;     // ent_coef "auto"
  double init_log_alpha = 0.0;  // alpha = 1 at start (or the fixed alpha if !auto_entropy)
  double target_entropy = 0.0;  // 0 means "auto": -act_dim
  // Weight initialisation: "torch" (PyTorch's default, as SB3) or "orthogonal" (zero biases;
  // gains sqrt(2) for hidden layers, 5/3 for the mean head, 1 for the log_std head and the
  // critics' output, as the JAX SAC whose published curves reports/results/sac-learning/ compares
  // with).
  std::string init = "torch";
  GuideMode guide = GuideMode::kNone;
  double beta = 3.0;    // AF-Guide's coe_int_r
  int num_threads = 1;  // learner threads (OpenMP), over whole networks
  uint64_t seed = 0;    // initial weights: SeedFor(seed, "sac/init"); updates: "sac/update"

  void Validate() const;
  // One line naming everything that shapes the checkpoint (compared on Load).
  std::string Describe() const;
};

struct SacStats {
  double actor_loss = 0;
  double critic_loss = 0;   // 0.5 * sum_j MSE(Q_e,j, y)
  double alpha_loss = 0;    // entropy-coefficient loss (0 without auto entropy)
  double alpha = 0;         // the alpha used in this update (pre-update value)
  double q_mean = 0;        // mean over the batch and both critics of Q_e(s, a)
  double logp_mean = 0;     // mean log pi(a~|s) (= -entropy estimate)
  double guide_loss = 0;    // MSE(Q_g(s, a), r_g), kCritic only
  double guide_q_mean = 0;  // mean Q_g(s, a), kCritic only
};

class SacAgent {
 public:
  explicit SacAgent(const SacConfig& config);

  // Actions for a batch of observations: obs (obs_dim x N) -> actions (act_dim x N), in [-1, 1].
  // deterministic: tanh(mean); else a tanh-squashed Gaussian sample with noise from rng
  // (A*N normals, column-major). Buffers are resized only when N changes.
  void Act(nn::CMatRef<float> obs, bool deterministic, Rng& rng, nn::MatRef<float> actions);

  // One gradient step on a batch sampled from the agent's replay buffer with its own RNG.
  SacStats TrainStep();
  // One gradient step on the given batch (noise drawn from the agent's RNG).
  SacStats Update(const SacBatch& batch);
  // One gradient step with explicit reparameterisation noise (A x B each) for pi(.|s) and
  // pi(.|s'): the golden test against PyTorch uses this.
  SacStats UpdateWithNoise(const SacBatch& batch, nn::CMatRef<float> noise_pi,
                           nn::CMatRef<float> noise_next);

  ReplayBuffer& buffer() { return buffer_; }
  const ReplayBuffer& buffer() const { return buffer_; }
  const SacConfig& config() const { return config_; }
  int64_t num_updates() const { return num_updates_; }
  double alpha() const;
  float log_alpha() const { return log_alpha_; }
  void set_log_alpha(float v) { log_alpha_ = v; }

  // Parameter stores (tests load reference weights through these). critic(j), target(j) for
  // j in {0, 1}; guide() exists when config.guide == kCritic.
  nn::ParamStore<float>& actor() { return actor_ps_; }
  nn::ParamStore<float>& critic(int j) { return critic_ps_[j]; }
  nn::ParamStore<float>& target(int j) { return target_ps_[j]; }
  nn::ParamStore<float>& guide();

  // Hash of every learned number (weights, targets, moments, log_alpha, RNG): equal hashes
  // mean bitwise-identical agents.
  uint64_t StateHash() const;

  // Everything for a bitwise-identical resume: config, weights, targets, Adam moments and step
  // counts, log_alpha, update count, update RNG, and (optionally) the replay buffer.
  void Save(const std::string& path, bool with_buffer = true) const;
  // Loads a file written by Save for the same configuration (afb::Error otherwise).
  void Load(const std::string& path);
  // Reads a checkpoint file back and checks its header and checksum (afb::Error if damaged).
  static void VerifyCheckpoint(const std::string& path);
  // Policy-only file (actor weights) for evaluation and deployment.
  void SavePolicy(const std::string& path) const;
  void LoadPolicy(const std::string& path);

  // Multiply-adds of one Update (for GFLOP/s reports).
  int64_t UpdateMacs() const;

 private:
  // Per-network forward caches for one update.
  struct ActorWork {
    nn::MlpCache<float> mlp;
    MatF head, dhead;  // (2A x B): rows [0, A) mean, [A, 2A) raw log_std
    nn::SquashedGaussianCache<float> dist;
    MatF logp, dlogp;  // (1 x B)
  };
  struct CriticWork {
    nn::MlpCache<float> on_batch, on_pi, on_next;  // Q(s, a), Q(s, a~), target Q(s', a')
    MatF q, q_pi, q_next, dq;                      // (1 x B)
    MatF dx_pi;                                    // (obs + act x B)
  };

  void Build();
  void AllocateWork(int B);
  void ActorSample(const nn::ParamStore<float>& ps, nn::CMatRef<float> obs,
                   nn::CMatRef<float> noise, ActorWork* w) const;
  template <typename F>
  void Parallel(int n, F&& f);
  std::string CheckpointConfig() const;

  SacConfig config_;
  float target_entropy_ = 0;
  nn::Mlp<float> actor_net_, critic_net_;  // layer definitions shared by every store below
  nn::ParamStore<float> actor_ps_, critic_ps_[2], target_ps_[2], guide_ps_;
  nn::Adam<float> actor_opt_, critic_opt_[2], guide_opt_, alpha_opt_;
  float log_alpha_ = 0, log_alpha_grad_ = 0;
  ReplayBuffer buffer_;
  Rng rng_;
  int64_t num_updates_ = 0;
  std::unique_ptr<nn::TaskTeam> team_;  // config.num_threads threads (the caller included)

  // Update work, sized for the batch (allocated once).
  int work_batch_ = -1;
  SacBatch batch_;
  MatF noise_pi_, noise_next_;
  ActorWork pi_, next_;
  CriticWork qw_[2], gw_;
  MatF x_sa_, x_pi_, x_next_;  // (obs + act x B) concat inputs
  MatF y_;                     // (1 x B) critic target
  // Act() buffers, sized for the last N.
  int act_n_ = -1;
  nn::MlpCache<float> act_mlp_;
  MatF act_head_, act_noise_, act_logp_;
  nn::SquashedGaussianCache<float> act_dist_;
};

const char* GuideModeName(GuideMode mode);

}  // namespace afb::sac
