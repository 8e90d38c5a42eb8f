#include "algos/online/online_loop.h"

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "algos/online/methods.h"
#include "algos/sac/sac.h"
#include "envs/env.h"
#include "reports/metric_sink.h"
#include "suite/core/atomic_file.h"
#include "suite/core/binary_io.h"
#include "suite/core/error.h"
#include "suite/core/rng.h"
#include "suite/core/timer.h"

namespace afb::online {
namespace {

namespace fs = std::filesystem;

constexpr const char kLoopMagic[] = "AFBLOOP1";
constexpr uint32_t kLoopVersion = 1;

// Appends one line to events.log (best effort; never fails a run).
void LogEvent(const std::string& run_dir, const std::string& line) {
  std::ofstream f(run_dir + "/events.log", std::ios::app);
  f << line << "\n";
}

// Averages of the update statistics since the last log.
struct TrainStats {
  double critic = 0, actor = 0, alpha = 0, q = 0;
  int64_t n = 0;
  void Add(const sac::SacStats& s) {
    critic += s.critic_loss;
    actor += s.actor_loss;
    alpha += s.alpha;
    q += s.q_mean;
    ++n;
  }
};

}  // namespace

void OnlineConfig::Validate() const {
  AFB_CHECK(!run_dir.empty(), "a run folder is required");
  AFB_CHECK_GT(total_steps, 0, "--steps");
  AFB_CHECK_GT(num_envs, 0, "--num-envs");
  AFB_CHECK_GE(learning_starts, 0, "--learning-starts");
  AFB_CHECK_GT(train_every, 0, "--train-every");
  AFB_CHECK_GT(eval_every, 0, "--eval-every");
  AFB_CHECK_GT(eval_episodes, 0, "--eval-episodes");
  AFB_CHECK_GE(checkpoint_every, 0, "--checkpoint-every");
  AFB_CHECK_GE(buffer_size, 0, "--buffer-size");
  AFB_CHECK_GT(batch_size, 0, "--batch-size");
  AFB_CHECK_GT(threads, 0, "--threads");
  AFB_CHECK(eval_every % num_envs == 0, "--eval-every ({}) must be a multiple of --num-envs ({})",
            eval_every, num_envs);
}

std::string OnlineConfig::ToJson() const {
  nlohmann::ordered_json j;
  j["task"] = task;
  j["env"] = env;
  j["method"] = method;
  j["seed"] = seed;
  j["total_steps"] = total_steps;
  j["num_envs"] = num_envs;
  j["learning_starts"] = learning_starts;
  j["train_every"] = train_every;
  j["eval_every"] = eval_every;
  j["eval_episodes"] = eval_episodes;
  j["checkpoint_every"] = checkpoint_every;
  j["buffer_size"] = buffer_size;
  j["batch_size"] = batch_size;
  j["ref_min"] = ref_min;
  j["ref_max"] = ref_max;
  j["afbench_version"] = AFB_VERSION;
  return j.dump(2) + "\n";
}

OnlineResult RunOnline(const OnlineConfig& config) {
  config.Validate();
  const MethodSpec& method = FindMethod(config.method);
  if (method.planner != PlannerKind::kNone)
    Fail("method {} needs the {} planner, which is not built yet (issue 6/8); use --method sac",
         method.report_name, PlannerName(method.planner));
  Stopwatch wall;
  OnlineResult result;

  // --- run folder: a different config in it is an error, a finished run is not redone ---
  const std::string& dir = config.run_dir;
  const std::string ckpt_dir = dir + "/checkpoint";
  const std::string config_json = config.ToJson();
  if (config.overwrite) fs::remove_all(dir);
  MakeDirs(ckpt_dir);
  if (fs::exists(dir + "/config.json")) {
    const std::string old = ReadFile(dir + "/config.json");
    if (old != config_json)
      Fail(
          "run folder {} holds a run with a different config; pass --overwrite to replace it "
          "or choose another --run-dir",
          dir);
  } else {
    WriteFileAtomic(dir + "/config.json", config_json);
  }

  // --- envs, agent, generators ---
  envs::EnvOptions train_options;
  train_options.num_threads = config.threads;
  envs::BatchedEnv env(config.env, config.num_envs, train_options);
  envs::EnvOptions eval_options = train_options;
  envs::BatchedEnv eval_env(config.env, config.eval_episodes, eval_options);
  const envs::EnvSpec& spec = env.spec();
  const int N = config.num_envs, A = spec.act_dim;

  sac::SacConfig sc;
  sc.obs_dim = spec.obs_dim;
  sc.act_dim = A;
  sc.batch_size = config.batch_size;
  sc.buffer_size = config.buffer_size > 0 ? config.buffer_size : config.total_steps;
  sc.guide = method.guide;
  sc.beta = method.beta;
  sc.num_threads = config.threads;
  sc.seed = SeedFor(config.seed, "sac");
  sac::SacAgent agent(sc);
  Rng act_rng(SeedFor(config.seed, "actions"));  // exploration: random and policy samples
  const uint64_t eval_seed = SeedFor(config.seed, "eval");

  envs::StepBatch batch = env.MakeBatch();
  nn::Mat<float> obs(spec.obs_dim, N), actions(A, N);
  std::vector<float> zero_rg(N, 0.0f);
  std::vector<double> episode_return(N, 0.0);
  int64_t step = 0;        // env steps taken
  int64_t eval_index = 0;  // evaluations done

  // --- resume from the last checkpoint ---
  const int64_t ckpt_every = config.checkpoint_every == 0
                                 ? 0
                                 : (config.checkpoint_every + config.eval_every - 1) /
                                       config.eval_every * config.eval_every;
  const std::string latest_path = ckpt_dir + "/LATEST";
  if (fs::exists(latest_path)) {
    const std::string latest = ReadFile(latest_path);
    int64_t at = -1;
    try {
      at = std::stoll(latest);
    } catch (const std::exception&) {
    }
    if (at < 0)
      Fail("{}: corrupt checkpoint pointer '{}'; remove the run folder or pass --overwrite",
           latest_path, latest);
    agent.Load(fmt::format("{}/agent-{}.bin", ckpt_dir, at));
    const std::string loop_path = fmt::format("{}/loop-{}.bin", ckpt_dir, at);
    const std::string payload = LoadBinaryFile(loop_path, kLoopMagic, kLoopVersion, "checkpoint");
    BinaryReader r(payload, loop_path);
    step = r.Get<int64_t>();
    eval_index = r.Get<int64_t>();
    act_rng.set_state(r.Get<Rng::State>());
    r.GetArrayExact(episode_return.data(), N);
    env.Reset(0, &batch);  // shapes; every env state is overwritten below
    for (int i = 0; i < N; ++i) {
      envs::EnvState s;
      s.Deserialize(r);
      env.SetState(i, s);
      env.Observe(i, batch.obs.col(i).data());
    }
    AFB_CHECK_EQ(step, at, "checkpoint step");
    result.resumed = true;
    LogEvent(dir, fmt::format("resume step={}", step));
  } else {
    env.Reset(SeedFor(config.seed, "train"), &batch);
    LogEvent(dir, fmt::format("start method={} seed={} steps={}", method.report_name, config.seed,
                              config.total_steps));
  }
  reports::MetricSink sink(dir + "/progress.csv", config.task, method.report_name, config.seed,
                           result.resumed ? step : -1);
  if (step >= config.total_steps) {
    result.already_finished = true;
    result.env_steps = step;
    return result;
  }

  auto save_checkpoint = [&] {
    agent.Save(fmt::format("{}/agent-{}.bin", ckpt_dir, step));
    BinaryWriter w;
    w.Put<int64_t>(step);
    w.Put<int64_t>(eval_index);
    w.Put(act_rng.state());
    w.PutArray(episode_return.data(), N);
    for (int i = 0; i < N; ++i) env.GetState(i).Serialize(w);
    SaveBinaryFile(fmt::format("{}/loop-{}.bin", ckpt_dir, step), kLoopMagic, kLoopVersion,
                   w.bytes());
    sink.Flush();
    const std::string old = fs::exists(latest_path) ? ReadFile(latest_path) : "";
    WriteFileAtomic(latest_path, std::to_string(step));
    if (!old.empty() && std::stoll(old) != step) {
      fs::remove(fmt::format("{}/agent-{}.bin", ckpt_dir, old));
      fs::remove(fmt::format("{}/loop-{}.bin", ckpt_dir, old));
    }
    LogEvent(dir, fmt::format("checkpoint step={}", step));
  };

  const bool scored = config.ref_max > config.ref_min;
  auto policy = [&](nn::CMatRef<float> o, nn::MatRef<float> a) {
    Rng unused(0);
    agent.Act(o, /*deterministic=*/true, unused, a);
  };

  ProgressBar bar(fmt::format("{} {} seed {}", config.task, method.report_name, config.seed),
                  config.total_steps, config.progress);
  bar.Update(step);
  TrainStats stats;
  std::vector<double> finished_returns;
  Stopwatch interval;
  int64_t interval_start = step;
  std::string status;

  // --- the loop: act, step, store, update, evaluate, checkpoint ---
  while (step < config.total_steps) {
    // Act: uniform random actions until learning_starts, then the stochastic policy.
    obs = batch.obs;
    if (step < config.learning_starts) {
      for (int i = 0; i < N; ++i)
        for (int k = 0; k < A; ++k) actions(k, i) = static_cast<float>(act_rng.Uniform(-1, 1));
    } else {
      agent.Act(obs, /*deterministic=*/false, act_rng, actions);
    }

    // Step; the replay buffer gets the real final observation of ended episodes.
    env.Step(actions, &batch);
    agent.buffer().Add(obs, actions, batch.reward.data(), batch.final_obs, batch.terminated.data(),
                       zero_rg.data());
    for (int i = 0; i < N; ++i) {
      episode_return[i] += batch.reward[i];
      if (batch.terminated[i] || batch.truncated[i]) {
        finished_returns.push_back(episode_return[i]);
        episode_return[i] = 0;
      }
    }

    // Update: one gradient step at every env step t >= learning_starts with t % every == 0.
    for (int64_t t = step; t < step + N; ++t)
      if (t >= config.learning_starts && t % config.train_every == 0) stats.Add(agent.TrainStep());
    step += N;
    if (config.on_step) config.on_step(step);

    // Evaluate and log.
    if (step % config.eval_every == 0) {
      const EvalResult ev = Evaluate(eval_env, SeedFor(eval_seed, eval_index++), policy);
      const double t = wall.Seconds();
      sink.Log(step, kEvalReturn, ev.mean_return, t);
      sink.Log(step, kEvalReturnStd, ev.std_return, t);
      sink.Log(step, kEvalLength, ev.mean_length, t);
      if (spec.has_goal) sink.Log(step, kEvalSuccess, ev.success_rate, t);
      const double score =
          scored ? 100.0 * (ev.mean_return - config.ref_min) / (config.ref_max - config.ref_min)
                 : 0.0;
      if (scored) sink.Log(step, kEvalScore, score, t);
      if (!finished_returns.empty()) {
        double s = 0;
        for (double x : finished_returns) s += x;
        sink.Log(step, kTrainEpisodeReturn, s / finished_returns.size(), t);
      }
      if (stats.n > 0) {
        sink.Log(step, kTrainCriticLoss, stats.critic / stats.n, t);
        sink.Log(step, kTrainActorLoss, stats.actor / stats.n, t);
        sink.Log(step, kTrainAlpha, stats.alpha / stats.n, t);
        sink.Log(step, kTrainQMean, stats.q / stats.n, t);
      }
      sink.Log(step, kTimeSps, (step - interval_start) / std::max(1e-9, interval.Seconds()), t);
      interval.Restart();
      interval_start = step;
      stats = TrainStats();
      finished_returns.clear();
      result.last_eval = ev;
      if (config.on_eval) config.on_eval(step, ev, agent);
      status = scored ? fmt::format("eval return {:.1f} score {:.1f}", ev.mean_return, score)
                      : fmt::format("eval return {:.2f}", ev.mean_return);
      if (ckpt_every > 0 && step % ckpt_every == 0 && step < config.total_steps) save_checkpoint();
    }
    bar.Update(step, status);
  }
  save_checkpoint();
  bar.Finish();
  LogEvent(dir, fmt::format("finish step={} wall_s={:.1f}", step, wall.Seconds()));
  result.env_steps = step;
  result.wall_s = wall.Seconds();
  return result;
}

}  // namespace afb::online
