#include "algos/online/online_loop.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "algos/nn/gemm.h"
#include "algos/online/checkpoint.h"
#include "algos/online/methods.h"
#include "algos/online/plan_pipeline.h"
#include "algos/online/run_folder.h"
#include "algos/planners/planner.h"
#include "algos/sac/sac.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/rng.h"
#include "core/stop_signals.h"
#include "core/timer.h"
#include "datasets/tasks.h"
#include "envs/env.h"
#include "envs/env_spec.h"
#include "reports/metric_sink.h"

namespace afb::online {
namespace {

// The first non-finite quantity of an update, or nullptr.
const char* NonFinite(const sac::SacStats& s) {
  if (!std::isfinite(s.critic_loss)) return "critic loss";
  if (!std::isfinite(s.actor_loss)) return "actor loss";
  if (!std::isfinite(s.q_mean)) return "Q value";
  if (!std::isfinite(s.alpha) || !std::isfinite(s.alpha_loss)) return "entropy coefficient";
  if (!std::isfinite(s.guide_loss)) return "guide critic loss";
  if (!std::isfinite(s.guide_q_mean)) return "guide Q value";
  return nullptr;
}

double NonFiniteValue(const sac::SacStats& s) {
  for (double v :
       {s.critic_loss, s.actor_loss, s.q_mean, s.alpha, s.alpha_loss, s.guide_loss, s.guide_q_mean})
    if (!std::isfinite(v)) return v;
  return 0;
}

// The first parameter block of the agent holding a non-finite value, or nullptr.
const char* NonFiniteParams(sac::SacAgent& agent, bool guided) {
  auto bad = [](const nn::ParamStore<float>& ps) {
    const float* p = ps.params();
    for (int64_t i = 0; i < ps.size(); ++i)
      if (!std::isfinite(p[i])) return true;
    return false;
  };
  if (bad(agent.actor())) return "actor parameters";
  if (bad(agent.critic(0)) || bad(agent.critic(1))) return "critic parameters";
  if (guided && bad(agent.guide())) return "guide critic parameters";
  return nullptr;
}

// The gradient step at env step t; a non-finite one stops the run (FailDiverged).
sac::SacStats CheckedTrainStep(sac::SacAgent& agent, const std::string& dir, int64_t t) {
  const sac::SacStats s = agent.TrainStep();
  if (const char* bad = NonFinite(s)) [[unlikely]]
    FailDiverged(dir, t, bad, NonFiniteValue(s));
  return s;
}

// Before a checkpoint keeps them: a non-finite parameter stops the run (FailDiverged).
void CheckParamsFinite(sac::SacAgent& agent, const MethodSpec& method, const std::string& dir,
                       int64_t step) {
  if (const char* bad = NonFiniteParams(agent, method.guide == sac::GuideMode::kCritic))
    FailDiverged(dir, step, bad, std::nan(""));
}

// Exploration before learning_starts: every action uniform in [-1, 1], env by env.
void RandomActions(Rng& rng, nn::Mat<float>* actions) {
  for (int i = 0; i < actions->cols(); ++i)
    for (int k = 0; k < actions->rows(); ++k)
      (*actions)(k, i) = static_cast<float>(rng.Uniform(-1, 1));
}

// What an evaluation's progress rows hold for a run.
struct Row {
  const TaskSpec& task;   // scored tasks get eval/normalized_score
  sac::GuideMode guide;   // kCritic: the guide critic's loss and Q
  bool planner = false;   // r_g and the planner's times
  bool has_goal = false;  // eval/success_rate
};

// One evaluation's rows (names in online_loop.h) at env step `step`, wall time t: the
// evaluation, the training averages since the last one, the phase times. Returns the normalized
// score (0 for an unscored task).
double LogRows(reports::MetricSink& sink, const Row& row, int64_t step, double t,
               const EvalResult& ev, const TrainStats& stats, const IntervalStats& iv,
               double eval_s, double interval_s) {
  sink.Log(step, kEvalReturn, ev.mean_return, t);
  sink.Log(step, kEvalReturnStd, ev.std_return, t);
  sink.Log(step, kEvalLength, ev.mean_length, t);
  if (row.has_goal) sink.Log(step, kEvalSuccess, ev.success_rate, t);
  const double score = row.task.scored() ? NormalizedScore(row.task, ev.mean_return) : 0.0;
  if (row.task.scored()) sink.Log(step, kEvalScore, score, t);
  if (iv.episodes > 0) sink.Log(step, kTrainEpisodeReturn, iv.episode_return / iv.episodes, t);
  if (stats.n > 0) {
    sink.Log(step, kTrainCriticLoss, stats.critic / stats.n, t);
    sink.Log(step, kTrainActorLoss, stats.actor / stats.n, t);
    sink.Log(step, kTrainAlpha, stats.alpha / stats.n, t);
    sink.Log(step, kTrainQMean, stats.q / stats.n, t);
    if (row.guide == sac::GuideMode::kCritic) {
      sink.Log(step, kTrainGuideLoss, stats.guide / stats.n, t);
      sink.Log(step, kTrainGuideQMean, stats.guide_q / stats.n, t);
    }
    sink.Log(step, kTimeUpdateMs, 1e3 * iv.update_s / stats.n, t);
  }
  if (row.planner) {
    sink.Log(step, kTrainGuideReward, iv.guide_reward / iv.env_steps, t);
    sink.Log(step, kTimePlannerUs, 1e6 * iv.planner_s / iv.env_steps, t);
    sink.Log(step, kTimePlannerWaitUs, 1e6 * iv.planner_wait_s / iv.env_steps, t);
  }
  sink.Log(step, kTimeEnvUs, 1e6 * iv.env_s / iv.env_steps, t);
  sink.Log(step, kTimeEvalS, eval_s, t);
  sink.Log(step, kTimeSps, iv.env_steps / std::max(1e-9, interval_s), t);
  return score;
}

// A run's evaluations (evaluate.h): the deterministic policy on the eval envs, seeded from
// SeedFor(run seed, "eval") and the evaluation's index, and their progress rows.
class Evaluations {
 public:
  Evaluations(const OnlineConfig& config, const MethodSpec& method, envs::BatchedEnv& env,
              sac::SacAgent& agent, planners::Planner* planner, reports::MetricSink& sink)
      : config_(config),
        method_(method),
        env_(env),
        agent_(agent),
        planner_(planner),
        sink_(sink),
        row_{.task = config.task,
             .guide = method.guide,
             .planner = planner != nullptr,
             .has_goal = env.spec().has_goal},
        seed_(SeedFor(config.seed, "eval")) {}

  // The evaluation at env step `step` (wall time wall_s; at the last one of a maze task also its
  // paths and the planner's targets, trajectories.csv) and its rows; the training averages and
  // phase times of `state` start again from zero. *status: the progress bar's line.
  EvalResult Run(int64_t step, double wall_s, LoopState* state, std::string* status) {
    const Stopwatch watch;
    const uint64_t seed = SeedFor(seed_, state->eval_index++);
    const auto policy = [this](nn::CMatRef<float> o, nn::MatRef<float> a) {
      Rng unused(0);
      agent_.Act(o, /*deterministic=*/true, unused, a);
    };
    EvalResult ev;
    if (step + config_.eval_every > config_.total_steps && row_.has_goal) {
      std::string csv;
      ev = EvaluateWithPaths(env_, seed, policy, planner_, config_.num_envs, method_.report_name,
                             &csv);
      WriteFileAtomic(config_.run_dir + "/trajectories.csv", csv);
    } else {
      ev = Evaluate(env_, seed, policy);
    }
    const double score = LogRows(sink_, row_, step, wall_s, ev, state->stats, state->iv,
                                 watch.Seconds(), interval_.Seconds());
    interval_.Restart();
    state->stats = TrainStats();
    state->iv = IntervalStats();
    *status = config_.task.scored()
                  ? fmt::format("eval return {:.1f} score {:.1f}", ev.mean_return, score)
                  : fmt::format("eval return {:.2f}", ev.mean_return);
    return ev;
  }

 private:
  const OnlineConfig& config_;
  const MethodSpec& method_;
  envs::BatchedEnv& env_;
  sac::SacAgent& agent_;
  planners::Planner* planner_;
  reports::MetricSink& sink_;
  const Row row_;
  const uint64_t seed_;
  Stopwatch interval_;  // since the last evaluation
};

}  // namespace

void GuideRewards(const float* next_obs, const float* goal, std::span<const float> sigma,
                  int num_envs, float* r_g) {
  const size_t D = sigma.size();
  for (int e = 0; e < num_envs; ++e) {
    double sum = 0;
    for (size_t d = 0; d < D; ++d) {
      const double z = (double(next_obs[e * D + d]) - double(goal[e * D + d])) / double(sigma[d]);
      sum += z * z;
    }
    r_g[e] = float(-std::sqrt(sum));
  }
}

OnlineResult RunOnline(const OnlineConfig& config) {
  config.Validate();
  // SIGTERM / SIGINT from here on: the loop checkpoints the current step, then stops. First, so
  // that every thread the run starts has them blocked (core/stop_signals.h).
  const StopSignals stop_signals;
  const MethodSpec& method = FindMethod(config.method);
  Stopwatch wall;
  OnlineResult result;

  // --- the planner (methods that have one): the cached, pretrained one for the task ---
  RunData run_data;
  const std::unique_ptr<planners::Planner> planner = LoadRunPlanner(config, &run_data);
  const RunData* data = planner ? &run_data : nullptr;

  // --- run folder: a different config in it is an error, a finished run is not redone ---
  const std::string& dir = config.run_dir;
  const std::string config_json = config.ToJson(data);
  const nn::ScopedGemmBackend gemm_scope(config.RunGemmBackend());
  const std::unique_ptr<RunLock> lock = OpenRunFolder(config, config_json, data);

  // --- envs, agent, per-step buffers (allocated once), the loop's state ---
  envs::BatchedEnv env(config.task.env, config.num_envs, config.TrainEnvOptions());
  envs::BatchedEnv eval_env(config.task.env, config.eval_episodes, config.TrainEnvOptions());
  const envs::EnvSpec& spec = env.spec();
  const int N = config.num_envs, D = spec.obs_dim;
  if (planner) {
    AFB_CHECK_EQ(planner->obs_dim(), D, "planner state size vs the env's observation size");
    planner->Allocate(N);
  }
  sac::SacAgent agent(config.AgentConfig(spec));
  envs::StepBatch batch = env.MakeBatch();
  nn::Mat<float> obs(D, N), actions(spec.act_dim, N);
  std::vector<uint8_t> ended(N, 0);
  LoopState st(N, SeedFor(config.seed, "actions"));
  int64_t& step = st.step;  // env steps taken
  IntervalStats& iv = st.iv;

  // --- resume from the last checkpoint, or start; a finished run is done ---
  result.resumed = ResumeOrStart(config, &st, agent, env, batch, planner.get());
  if (step >= config.total_steps) {  // its files are left as they are
    result.already_finished = true;
    result.env_steps = step;
    return result;
  }
  reports::MetricSink sink(dir + "/progress.csv", config.task.name, method.report_name, config.seed,
                           result.resumed ? step : -1);

  // Planning runs behind the env on its own thread; its r_g reach the replay buffer as its jobs
  // finish.
  const std::unique_ptr<PlanPipeline> pipe =
      StartPlanPipeline(planner.get(), agent, D, config.planner_lag, &iv);
  auto save_checkpoint = [&] {
    AFB_CHECK(!pipe || pipe->idle(), "checkpoint while the planner is planning");
    SaveCheckpoint(dir + "/checkpoint", st, agent, env, planner.get(), sink);
    LogEvent(dir, fmt::format("checkpoint step={}", step));
  };
  const int64_t ckpt_every = config.CheckpointEvery();
  Evaluations evaluations(config, method, eval_env, agent, planner.get(), sink);
  ProgressBar bar(fmt::format("{} {} seed {}", config.task.name, method.report_name, config.seed),
                  config.total_steps, config.progress);
  bar.Update(step);
  std::string status;

  // --- the loop: plan, act, step, store, update; evaluate, checkpoint ---
  while (step < config.total_steps) {
    // Plan: the planner's target s~(t+1) for every env from obs_t, on the planner's thread
    // (usually handed over with the last step's results).
    obs = batch.obs;
    if (pipe && !pipe->begun()) pipe->Begin(obs.data());

    // Act: uniform random actions until learning_starts, then the stochastic policy.
    if (step < config.learning_starts)
      RandomActions(st.act_rng, &actions);
    else
      agent.Act(obs, /*deterministic=*/false, st.act_rng, actions);

    // Step; the replay buffer gets the real final observation of ended episodes, and r_g is
    // measured against it (by the planner's job for this step: r_g nullptr, pending in the buffer
    // till then, or 0 without a planner).
    iv.env_s += SecondsOf([&] { env.Step(actions, &batch); });
    agent.buffer().Add(obs, actions, batch.reward.data(), batch.final_obs, batch.terminated.data(),
                       nullptr);
    st.TrackEpisodes(batch, &ended);
    // The step's results go to the planner's job, with obs_t+1 for the next one unless an
    // evaluation (and maybe a checkpoint of the planner's state) or the end comes first.
    // A stop asked for now takes effect at the end of this step (the planner gets no next job).
    const bool stop = StopSignals::Requested() && step + N < config.total_steps;
    if (pipe) {
      const bool next =
          (step + N) % config.eval_every != 0 && step + N < config.total_steps && !stop;
      pipe->Step(batch.final_obs.data(), batch.reward.data(), ended.data(),
                 next ? batch.obs.data() : nullptr);
      pipe->Collect();
    }

    // Update: one gradient step at every env step t >= learning_starts with t % every == 0. A
    // non-finite one stops the run: the folder is marked failed, the last good checkpoint stays.
    iv.update_s += SecondsOf([&] {
      for (int64_t t = step; t < step + N; ++t)
        if (t >= config.learning_starts && t % config.train_every == 0)
          st.stats.Add(CheckedTrainStep(agent, dir, t));
    });
    step += N;
    iv.env_steps += N;
    if (config.on_step) config.on_step(step);

    // Evaluate and log (the planner idle: every job of the interval taken); checkpoint.
    if (step % config.eval_every == 0) {
      DrainPlanner(pipe.get(), &iv);
      result.last_eval = evaluations.Run(step, wall.Seconds(), &st, &status);
      if (config.on_eval) config.on_eval(step, result.last_eval, agent);
      if (ckpt_every > 0 && step % ckpt_every == 0 && step < config.total_steps) {
        CheckParamsFinite(agent, method, dir, step);
        save_checkpoint();
      }
    }
    bar.Update(step, status);
    if (stop) {  // this step's checkpoint, then the run stops (the same command resumes it)
      DrainPlanner(pipe.get(), &iv);
      save_checkpoint();
      bar.Finish();
      ThrowInterrupted(dir, step);
    }
  }

  // --- finish: the last checkpoint ---
  DrainPlanner(pipe.get(), &iv);
  CheckParamsFinite(agent, method, dir, step);
  save_checkpoint();
  bar.Finish();
  LogEvent(dir, fmt::format("finish step={} wall_s={:.1f}", step, wall.Seconds()));
  result.env_steps = step;
  result.wall_s = wall.Seconds();
  return result;
}

}  // namespace afb::online
