#include "algos/online/online_loop.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>
#include <utility>

#include "algos/nn/gemm.h"
#include "algos/online/checkpoint.h"
#include "algos/online/methods.h"
#include "algos/online/plan_pipeline.h"
#include "algos/online/run_folder.h"
#include "algos/planners/planner_cache.h"
#include "algos/sac/sac.h"
#include "core/atomic_file.h"
#include "core/binary_io.h"
#include "core/error.h"
#include "core/rng.h"
#include "core/timer.h"
#include "datasets/tasks.h"
#include "envs/env.h"
#include "envs/env_spec.h"
#include "reports/metric_sink.h"

namespace afb::online {
namespace {

namespace fs = std::filesystem;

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
  // that every thread the run starts has them blocked (run_folder.h).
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
  const std::string ckpt_dir = dir + "/checkpoint";
  const std::string config_json = config.ToJson(data);
  const nn::ScopedGemmBackend gemm_scope(config.RunGemmBackend());
  const std::unique_ptr<RunLock> lock = OpenRunFolder(config, config_json, data);

  // --- envs, agent, generators ---
  envs::EnvOptions train_options;
  train_options.num_threads = config.threads;
  train_options.capsule_inertia = config.capsule_inertia;
  envs::BatchedEnv env(config.task.env, config.num_envs, train_options);
  envs::EnvOptions eval_options = train_options;
  envs::BatchedEnv eval_env(config.task.env, config.eval_episodes, eval_options);
  const envs::EnvSpec& spec = env.spec();
  const int N = config.num_envs, A = spec.act_dim, D = spec.obs_dim;
  if (planner) {
    AFB_CHECK_EQ(planner->obs_dim(), D, "planner state size vs the env's observation size");
    planner->Allocate(N);
  }

  sac::SacAgent agent(config.AgentConfig(spec));
  const uint64_t eval_seed = SeedFor(config.seed, "eval");

  // Per-step buffers, allocated once.
  envs::StepBatch batch = env.MakeBatch();
  nn::Mat<float> obs(D, N), actions(A, N);
  std::vector<uint8_t> ended(N, 0);
  LoopState st(N, SeedFor(config.seed, "actions"));
  int64_t& step = st.step;  // the loop's state under its own names
  int64_t& eval_index = st.eval_index;
  Rng& act_rng = st.act_rng;
  std::vector<double>& episode_return = st.episode_return;
  TrainStats& stats = st.stats;
  IntervalStats& iv = st.iv;

  // --- resume from the last checkpoint ---
  const int64_t ckpt_every = config.CheckpointEvery();
  const std::string latest_path = ckpt_dir + "/LATEST";
  if (ResumeNewestCheckpoint(ckpt_dir, &st, agent, env, batch, planner.get(), method.report_name)) {
    result.resumed = true;
    LogEvent(dir, fmt::format("resume step={} commit={}", step, config.commit));
  } else {
    env.Reset(SeedFor(config.seed, "train"), &batch);
    LogEvent(dir, config.StartEvent());
  }
  reports::MetricSink sink(dir + "/progress.csv", config.task.name, method.report_name, config.seed,
                           result.resumed ? step : -1);
  if (step >= config.total_steps) {
    result.already_finished = true;
    result.env_steps = step;
    return result;
  }

  std::unique_ptr<PlanPipeline> pipe;  // the planner's thread (set up below)
  auto save_checkpoint = [&] {
    AFB_CHECK(!pipe || pipe->idle(), "checkpoint while the planner is planning");
    SaveCheckpoint(ckpt_dir, st, agent, env, planner.get(), sink);
    LogEvent(dir, fmt::format("checkpoint step={}", step));
  };

  auto policy = [&](nn::CMatRef<float> o, nn::MatRef<float> a) {
    Rng unused(0);
    agent.Act(o, /*deterministic=*/true, unused, a);
  };

  ProgressBar bar(fmt::format("{} {} seed {}", config.task.name, method.report_name, config.seed),
                  config.total_steps, config.progress);
  bar.Update(step);
  Stopwatch interval, phase;
  std::string status;

  // Planning runs behind the env on its own thread (declared after the planner and the agent:
  // destroyed first). Its r_g reach the replay buffer as the jobs finish.
  if (planner) {
    pipe = std::make_unique<PlanPipeline>(planner.get(), N, D, config.planner_lag,
                                          [&](const float* rg) {
                                            agent.buffer().FillGuideRewards(rg, N);
                                            for (int i = 0; i < N; ++i) iv.guide_reward += rg[i];
                                          });
    agent.buffer().DeferGuideRewards([&] { pipe->CollectOne(); });
  }
  auto drain_planner = [&] {
    if (!pipe) return;
    pipe->Drain();
    iv.planner_s += pipe->TakePlannerSeconds();
    iv.planner_wait_s += pipe->TakeWaitSeconds();
  };

  // A non-finite update or parameter stops the run at once: the folder is marked failed and the
  // last good checkpoint stays.
  auto diverged = [&](const char* what, double value) {
    MarkFailed(dir, {.reason = "diverged", .step = step, .quantity = what, .value = value});
    LogEvent(dir, fmt::format("diverged step={} quantity=\"{}\" value={}", step, what, value));
    const std::string kept = fs::exists(latest_path) ? ReadFile(latest_path) : "none";
    Fail(
        "run diverged at env step {}: {} is {}; the run folder is marked failed, its last good "
        "checkpoint (step {}) is kept ({})",
        step, what, value, kept, dir);
  };

  // --- the loop: plan, act, step, guide reward, store, update, evaluate, checkpoint ---
  while (step < config.total_steps) {
    // Plan: the planner's target s~(t+1) for every env from obs_t, on the planner's thread
    // (usually handed over with the last step's results).
    obs = batch.obs;
    if (pipe && !pipe->begun()) pipe->Begin(obs.data());

    // Act: uniform random actions until learning_starts, then the stochastic policy.
    if (step < config.learning_starts) {
      for (int i = 0; i < N; ++i)
        for (int k = 0; k < A; ++k) actions(k, i) = static_cast<float>(act_rng.Uniform(-1, 1));
    } else {
      agent.Act(obs, /*deterministic=*/false, act_rng, actions);
    }

    // Step; the replay buffer gets the real final observation of ended episodes, and r_g is
    // measured against it (by the planner's job for this step; pending in the buffer till then).
    phase.Restart();
    env.Step(actions, &batch);
    iv.env_s += phase.Seconds();
    // (r_g nullptr: pending until the planner's job gives it, or 0 without a planner)
    agent.buffer().Add(obs, actions, batch.reward.data(), batch.final_obs, batch.terminated.data(),
                       nullptr);
    for (int i = 0; i < N; ++i) {
      episode_return[i] += batch.reward[i];
      ended[i] = batch.terminated[i] || batch.truncated[i];
      if (ended[i]) {
        iv.episode_return += episode_return[i];
        ++iv.episodes;
        episode_return[i] = 0;
      }
    }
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

    // Update: one gradient step at every env step t >= learning_starts with t % every == 0.
    phase.Restart();
    for (int64_t t = step; t < step + N; ++t)
      if (t >= config.learning_starts && t % config.train_every == 0) {
        const sac::SacStats s = agent.TrainStep();
        if (const char* bad = NonFinite(s)) [[unlikely]] {
          step = t;
          diverged(bad, NonFiniteValue(s));
        }
        stats.Add(s);
      }
    iv.update_s += phase.Seconds();
    step += N;
    iv.env_steps += N;
    if (config.on_step) config.on_step(step);

    // Evaluate and log (the planner idle: every job of the interval taken).
    if (step % config.eval_every == 0) {
      drain_planner();
      const bool final_eval = step + config.eval_every > config.total_steps;
      phase.Restart();
      const uint64_t seed = SeedFor(eval_seed, eval_index++);
      EvalResult ev;
      if (final_eval && spec.has_goal) {  // the paths too, and the planner's targets
        std::string csv;
        ev = EvaluateWithPaths(eval_env, seed, policy, planner.get(), N, method.report_name, &csv);
        WriteFileAtomic(dir + "/trajectories.csv", csv);
      } else {
        ev = Evaluate(eval_env, seed, policy);
      }
      const double eval_s = phase.Seconds();
      const Row row{.task = config.task,
                    .guide = method.guide,
                    .planner = planner != nullptr,
                    .has_goal = spec.has_goal};
      const double score =
          LogRows(sink, row, step, wall.Seconds(), ev, stats, iv, eval_s, interval.Seconds());
      interval.Restart();
      stats = TrainStats();
      iv = IntervalStats();
      result.last_eval = ev;
      if (config.on_eval) config.on_eval(step, ev, agent);
      status = config.task.scored()
                   ? fmt::format("eval return {:.1f} score {:.1f}", ev.mean_return, score)
                   : fmt::format("eval return {:.2f}", ev.mean_return);
      if (ckpt_every > 0 && step % ckpt_every == 0 && step < config.total_steps) {
        if (const char* bad = NonFiniteParams(agent, method.guide == sac::GuideMode::kCritic))
          diverged(bad, std::nan(""));
        save_checkpoint();
      }
    }
    bar.Update(step, status);
    if (stop) {
      drain_planner();
      save_checkpoint();
      bar.Finish();
      LogEvent(dir, fmt::format("interrupted step={} signal={}", step, StopSignals::Signal()));
      throw Interrupted(fmt::format(
          "stopped by signal {} at env step {}; its checkpoint is written and the same command "
          "resumes it ({})",
          StopSignals::Signal(), step, dir));
    }
  }
  drain_planner();
  if (const char* bad = NonFiniteParams(agent, method.guide == sac::GuideMode::kCritic))
    diverged(bad, std::nan(""));
  save_checkpoint();
  bar.Finish();
  LogEvent(dir, fmt::format("finish step={} wall_s={:.1f}", step, wall.Seconds()));
  result.env_steps = step;
  result.wall_s = wall.Seconds();
  return result;
}

}  // namespace afb::online
