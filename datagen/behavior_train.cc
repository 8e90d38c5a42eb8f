#include "datagen/behavior_train.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "algos/online/online_loop.h"
#include "algos/sac/sac.h"
#include "core/atomic_file.h"
#include "core/build_info.h"
#include "core/error.h"
#include "core/rng.h"
#include "core/timer.h"
#include "datagen/antmaze_recipe.h"
#include "datagen/locomotion_recipe.h"
#include "datagen/policy_rollout.h"
#include "datasets/tasks.h"
#include "envs/env.h"

namespace afb::data {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

Json EvalJson(const online::EvalResult& ev, const TaskSpec& task, bool has_goal) {
  Json j;
  j["mean_return"] = ev.mean_return;
  j["std_return"] = ev.std_return;
  j["mean_length"] = ev.mean_length;
  if (task.scored()) j["normalized_score"] = NormalizedScore(task, ev.mean_return);
  if (has_goal) j["success_rate"] = ev.success_rate;
  j["episodes"] = ev.returns.size();
  j["returns"] = ev.returns;
  return j;
}

void CopyFileAtomic(const std::string& from, const std::string& to) {
  WriteFileAtomic(to, ReadFile(from));
}

}  // namespace

double DefaultMediumScore(const std::string& env) {
  if (env == "halfcheetah") return 40.0;
  if (env == "hopper") return 50.0;
  if (env == "walker2d") return 65.0;
  return -1.0;
}

std::string MediumReplayPath(const std::string& out, const std::string& env) {
  return fmt::format("{}/{}-medium-replay.hdf5", out, env);
}

BehaviorTrainResult TrainBehavior(const BehaviorTrainConfig& config) {
  AFB_CHECK(!config.out.empty(), "behavior train needs an output folder");
  AFB_CHECK_GT(config.eval_every, int64_t{0}, "--eval-every");
  AFB_CHECK(config.total_steps % config.eval_every == 0,
            "--steps ({}) must be a multiple of --eval-every ({}) so the final policy is evaluated",
            config.total_steps, config.eval_every);
  if (config.replay_at > 0)
    AFB_CHECK(config.replay_at == config.total_steps, "replay_at {} != total_steps {}",
              config.replay_at, config.total_steps);
  const envs::EnvSpec spec = envs::MakeEnvSpec(config.env);  // validates the name
  const TaskSpec task = EnvTask(config.env);
  const bool scored = task.scored();
  const double medium_score =
      config.medium_score >= 0 ? config.medium_score : DefaultMediumScore(config.env);
  AFB_CHECK(medium_score < 0 || scored, "env {} has no D4RL score reference for --medium-score",
            config.env);
  const std::string out = config.out;
  MakeDirs(out + "/snapshots");
  const std::string git = BuildCommit();
  Stopwatch wall;

  // --- the online run: SB3 defaults, one gradient step per env step ---
  online::OnlineConfig oc;
  oc.task = task;
  oc.method = "sac";
  oc.seed = config.seed;
  oc.total_steps = config.total_steps;
  oc.num_envs = 1;
  oc.learning_starts = 100;
  oc.train_every = 1;
  oc.eval_every = config.eval_every;
  oc.eval_episodes = config.eval_episodes;
  oc.checkpoint_every = config.checkpoint_every;
  oc.buffer_size =
      config.buffer_size > 0 ? config.buffer_size : std::min<int64_t>(config.total_steps, 1000000);
  oc.extend = config.extend;
  oc.threads = config.threads;
  oc.run_dir = out + "/run";
  oc.gemm = config.gemm;
  oc.progress = config.progress;

  Json training;
  training["env"] = config.env;
  training["seed"] = config.seed;
  training["total_steps"] = config.total_steps;
  training["eval_every"] = config.eval_every;
  training["eval_episodes"] = config.eval_episodes;
  training["checkpoint_every"] = config.checkpoint_every;
  training["buffer_size"] = oc.buffer_size;
  training["num_envs"] = oc.num_envs;
  training["learning_starts"] = oc.learning_starts;
  training["train_every"] = oc.train_every;
  training["batch_size"] = oc.batch_size;
  training["algorithm"] = "SAC, Stable-Baselines3 v1.3.0 defaults (facts.md §5)";
  training["gemm"] = oc.RunGemm();  // what a bitwise rerun (medium-replay) must use

  // Sampled-action evaluation of a snapshot (the data's policy mode).
  envs::EnvOptions eval_options;
  eval_options.num_threads = config.threads;
  envs::BatchedEnv stoch_env(config.env, config.eval_episodes, eval_options);
  const uint64_t stoch_seed = SeedFor(uint64_t(config.seed), "behavior/eval");
  const uint64_t noise_seed = SeedFor(uint64_t(config.seed), "behavior/noise");

  BehaviorTrainResult result;
  const std::string medium_path = out + "/medium.policy", expert_path = out + "/expert.policy";
  if (fs::exists(medium_path)) result.medium_step = ReadPolicySidecar(medium_path)["env_steps"];
  Json expert_info;  // sidecar of the best snapshot so far
  if (fs::exists(expert_path)) {
    expert_info = Json::parse(ReadFile(PolicySidecarPath(expert_path)));
    result.expert_step = expert_info["env_steps"];
    result.expert_return = expert_info["sampled_eval"]["mean_return"];
  }
  if (config.stop_at_medium && result.medium_step >= 0) {
    result.stopped = true;
    result.env_steps = result.medium_step;
    return result;
  }
  auto write_status = [&](int64_t step) {
    Json s;
    s["env"] = config.env;
    s["env_steps"] = step;
    s["total_steps"] = config.total_steps;
    s["medium_step"] = result.medium_step;
    s["expert_step"] = result.expert_step;
    s["expert_sampled_return"] = result.expert_return;
    s["command"] = config.command;
    WriteFileAtomic(out + "/status.json", s.dump(2) + "\n");
  };

  oc.on_eval = [&](int64_t step, const online::EvalResult& ev, const sac::SacAgent& agent) {
    // Snapshot the actor, then evaluate it with sampled actions.
    const std::string snap = fmt::format("{}/snapshots/step-{}.policy", out, step);
    agent.SavePolicy(snap);
    BehaviorPolicy policy(config.env, snap);
    Rng noise(SeedFor(noise_seed, uint64_t(step)));
    const online::EvalResult sampled = online::Evaluate(
        stoch_env, SeedFor(stoch_seed, uint64_t(step)),
        [&](nn::CMatRef<float> o, nn::MatRef<float> a) { policy.Act(o, false, noise, a); });
    Json info;
    info["format"] =
        "afbench behavior policy: SAC actor (SacAgent::SavePolicy), 2x256 ReLU, "
        "tanh-Gaussian";
    info["env"] = config.env;
    info["label"] = "snapshot";
    info["env_steps"] = step;
    info["deterministic_eval"] = EvalJson(ev, task, spec.has_goal);
    info["sampled_eval"] = EvalJson(sampled, task, spec.has_goal);
    info["training"] = training;
    info["command"] = config.command;
    info["git_commit"] = git;
    info["afbench_version"] = AFB_VERSION;
    WriteFileAtomic(PolicySidecarPath(snap), info.dump(2) + "\n");
    const double score = scored ? NormalizedScore(task, sampled.mean_return) : 0.0;

    // Medium: the first evaluation reaching the threshold; its replay buffer is medium-replay
    // (written first: medium.policy marks both as done).
    const bool replay_now = config.replay_at > 0 && step == config.replay_at;
    const bool medium_now = config.replay_at == 0 && result.medium_step < 0 && medium_score >= 0 &&
                            score >= medium_score;
    if (replay_now || medium_now) {
      ReplaySource src{config.env, oc.num_envs, config.seed, config.threads};
      OfflineDataset replay = ReplayBufferToDataset(agent.buffer(), src);
      replay.metadata[kMetaRecipe] = std::string(fmt::format(
          "D4RL medium-replay: the SAC replay buffer of `{}` up to env step {} (the medium "
          "policy's step); timeouts and infos/qpos,qvel by replaying the stored actions",
          config.command, step));
      replay.metadata[kMetaSeed] = int64_t(config.seed);
      replay.metadata[kMetaTask] = config.env + "-medium-replay";
      replay.metadata["algorithm"] = std::string("SAC");
      replay.metadata["iteration"] = int64_t(step);
      WriteDataset(MediumReplayPath(out, config.env), replay);
    }
    if (medium_now) {
      Json m = info;
      m["label"] = "medium";
      m["medium_threshold_normalized_score"] = medium_score;
      m["selection"] = fmt::format(
          "first evaluation whose sampled-action return reaches normalized score {}", medium_score);
      CopyFileAtomic(snap, medium_path);
      WriteFileAtomic(PolicySidecarPath(medium_path), m.dump(2) + "\n");
      result.medium_step = step;
    }

    // Expert: the best sampled-action return so far (the sidecar says how far training got).
    if (config.replay_at == 0) {
      const bool better = result.expert_step < 0 || sampled.mean_return > result.expert_return;
      if (better) {
        CopyFileAtomic(snap, expert_path);
        result.expert_step = step;
        result.expert_return = sampled.mean_return;
        expert_info = info;
        expert_info["label"] = "expert";
      }
      Json& e = expert_info;
      e["selection"] =
          fmt::format("best sampled-action evaluation among those up to env step {} of {}", step,
                      config.total_steps);
      e["evaluated_up_to"] = step;
      e["training_finished"] = step >= config.total_steps;
      WriteFileAtomic(PolicySidecarPath(expert_path), e.dump(2) + "\n");
      if (step >= config.total_steps) {
        Json f = info;
        f["label"] = "final";
        CopyFileAtomic(snap, out + "/final.policy");
        WriteFileAtomic(out + "/final.json", f.dump(2) + "\n");
      }
    }
    write_status(step);
  };

  // stop_at_medium: leave right after the first checkpoint taken with a medium policy (RunOnline
  // checkpoints every checkpoint_every rounded up to eval_every, after the evaluation hook).
  struct Stop {
    int64_t step;
  };
  const int64_t ckpt_every =
      (config.checkpoint_every + config.eval_every - 1) / config.eval_every * config.eval_every;
  if (config.stop_at_medium && ckpt_every > 0) {
    oc.on_step = [&](int64_t step) {
      const int64_t last = step - oc.num_envs;  // the step the loop just evaluated/checkpointed
      if (result.medium_step >= 0 && last > 0 && last % ckpt_every == 0 &&
          last < config.total_steps)
        throw Stop{last};
    };
  }
  online::OnlineResult r;
  try {
    r = online::RunOnline(oc);
  } catch (const Stop& stop) {
    r.env_steps = stop.step;
    result.stopped = true;
  }
  result.env_steps = r.env_steps;
  result.finished = r.env_steps >= config.total_steps;
  result.wall_s = wall.Seconds();
  if (config.replay_at == 0) write_status(r.env_steps);
  return result;
}

ExpertSelectResult SelectExpert(const ExpertSelectConfig& config) {
  AFB_CHECK_GT(config.top, 0, "--top");
  AFB_CHECK_GT(config.episodes, 0, "--episodes");
  const fs::path snaps = fs::path(config.run) / "snapshots";
  AFB_CHECK(fs::is_directory(snaps), "{}: no snapshots/ folder (not a `behavior train` folder)",
            config.run);

  // every snapshot with its training evaluation
  struct Snap {
    int64_t step;
    double ret;
    std::string policy;
    Json info;
  };
  std::vector<Snap> all;
  for (const auto& entry : fs::directory_iterator(snaps)) {
    if (entry.path().extension() != ".policy") continue;
    const std::string policy = entry.path().string();
    Json info = Json::parse(ReadFile(PolicySidecarPath(policy)), nullptr, false);
    AFB_CHECK(!info.is_discarded() && info.contains("sampled_eval") && info.contains("env_steps"),
              "{}: not a snapshot sidecar", PolicySidecarPath(policy));
    all.push_back({info["env_steps"].get<int64_t>(),
                   info["sampled_eval"]["mean_return"].get<double>(), policy, std::move(info)});
  }
  AFB_CHECK(!all.empty(), "{}: no snapshots", snaps.string());
  std::sort(all.begin(), all.end(), [](const Snap& a, const Snap& b) {
    return a.ret != b.ret ? a.ret > b.ret : a.step < b.step;
  });
  ExpertSelectResult result;
  for (const Snap& s : all) result.evaluated_up_to = std::max(result.evaluated_up_to, s.step);
  const std::string env = all[0].info.value("env", "");
  const Json& training = all[0].info["training"];
  const int64_t total = training.value("total_steps", int64_t{0});
  result.training_finished = total > 0 && result.evaluated_up_to >= total;
  const TaskSpec task = EnvTask(env);
  const bool scored = task.scored();
  const bool has_goal = envs::MakeEnvSpec(env).has_goal;

  const bool reacher = env == "ant-goal";
  envs::EnvOptions options;
  options.num_threads = config.threads;
  std::unique_ptr<envs::BatchedEnv> eval_env;  // locomotion: the sampled-action episodes
  if (!reacher) eval_env = std::make_unique<envs::BatchedEnv>(env, config.episodes, options);
  const uint64_t env_seed = SeedFor(config.seed, "behavior/select");
  const int n = std::min<int>(config.top, static_cast<int>(all.size()));
  int best = -1;
  int64_t best_reached = 0;
  Json candidates = Json::array();
  online::EvalResult best_eval;
  AntMazeRecipe umaze;  // the reacher's measure: D4RL-recipe umaze episodes
  umaze.task = FindTask("antmaze-umaze");
  umaze.size = int64_t{config.episodes} * (umaze.max_episode_steps + 1);
  umaze.num_envs = config.episodes;
  umaze.seed = config.seed;
  umaze.threads = config.threads;
  umaze.progress = ProgressBar::Mode::kNever;
  for (int k = 0; k < n; ++k) {
    const Snap& s = all[k];
    ExpertCandidate c;
    c.step = s.step;
    c.training_return = s.ret;
    Json cj;
    cj["env_steps"] = c.step;
    cj["training_sampled_return"] = c.training_return;
    online::EvalResult ev;
    if (reacher) {
      umaze.policy = s.policy;
      AntMazeStats st;
      MakeAntMazeDataset(umaze, &st);
      c.success_rate = static_cast<double>(st.reached_target) / st.episodes;
      cj["umaze_success_rate"] = c.success_rate;
      cj["umaze_reached_target"] = st.reached_target;
    } else {
      BehaviorPolicy policy(env, s.policy);
      Rng noise(SeedFor(SeedFor(config.seed, "behavior/select/noise"), uint64_t(s.step)));
      ev = online::Evaluate(*eval_env, env_seed, [&](nn::CMatRef<float> o, nn::MatRef<float> a) {
        policy.Act(o, false, noise, a);
      });
      c.mean_return = ev.mean_return;
      c.std_return = ev.std_return;
      c.normalized_score = scored ? NormalizedScore(task, ev.mean_return) : 0.0;
      cj["mean_return"] = c.mean_return;
      cj["std_return"] = c.std_return;
      if (scored) cj["normalized_score"] = c.normalized_score;
    }
    result.candidates.push_back(c);
    candidates.push_back(cj);
    const ExpertCandidate* b = best < 0 ? nullptr : &result.candidates[best];
    if (!b || (reacher ? c.success_rate > b->success_rate : c.mean_return > b->mean_return)) {
      best = k;
      best_eval = ev;
      if (reacher) best_reached = cj["umaze_reached_target"].get<int64_t>();
    }
  }
  result.chosen = result.candidates[best];
  result.out = config.out.empty() ? config.run + "/expert-selected.policy" : config.out;

  Json info = all[best].info;
  if (reacher) {
    info["label"] = "goal reacher (antmaze datasets)";
    Json u;
    u["task"] = umaze.task.name;
    u["episodes"] = config.episodes;
    u["success_rate"] = result.chosen.success_rate;
    u["reached_target"] = best_reached;
    u["how"] = "sampled actions + N(0, 0.2^2) noise, the D4RL recipe of `afbench dataset make`";
    info["umaze_eval"] = u;
    info["selection"] = fmt::format(
        "best umaze success in {} D4RL-recipe episodes among the {} snapshots with the best "
        "training evaluations (of {} up to env step {})",
        config.episodes, n, all.size(), result.evaluated_up_to);
  } else {
    info["label"] = "expert";
    info["training_sampled_eval"] = info["sampled_eval"];
    info["sampled_eval"] = EvalJson(best_eval, task, has_goal);
    info["selection"] = fmt::format(
        "best mean return of {} sampled-action episodes among the {} snapshots with the best "
        "training evaluations (of {} up to env step {})",
        config.episodes, n, all.size(), result.evaluated_up_to);
  }
  info["select_command"] = config.command;
  info["select_candidates"] = candidates;
  info["evaluated_up_to"] = result.evaluated_up_to;
  info["training_finished"] = result.training_finished;
  const std::string dir = fs::path(result.out).parent_path().string();
  if (!dir.empty()) MakeDirs(dir);
  CopyFileAtomic(all[best].policy, result.out);
  WriteFileAtomic(PolicySidecarPath(result.out), info.dump(2) + "\n");
  return result;
}

}  // namespace afb::data
