#include "algos/online/checkpoint.h"

#include <fmt/format.h>

#include <cstdio>
#include <filesystem>

#include "algos/online/methods.h"
#include "algos/online/run_config.h"
#include "algos/online/run_folder.h"
#include "algos/planners/planner.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/rng.h"
#include "envs/env.h"
#include "reports/metric_sink.h"

namespace afb::online {
namespace {

constexpr const char kLoopMagic[] = "AFBLOOP1";
constexpr uint32_t kLoopVersion = 3;  // 2: planner state after the env states; 3: interval sums

std::string AgentPath(const std::string& ckpt_dir, int64_t at) {
  return fmt::format("{}/agent-{}.bin", ckpt_dir, at);
}
std::string LoopPath(const std::string& ckpt_dir, int64_t at) {
  return fmt::format("{}/loop-{}.bin", ckpt_dir, at);
}

// Reads generation `at` (agent, then the loop's state) over everything.
void LoadCheckpoint(const std::string& ckpt_dir, int64_t at, LoopState* state, sac::SacAgent& agent,
                    envs::BatchedEnv& env, envs::StepBatch& batch, planners::Planner* planner,
                    const std::string& method_name) {
  agent.Load(AgentPath(ckpt_dir, at));
  const std::string loop_path = LoopPath(ckpt_dir, at);
  const std::string payload = LoadBinaryFile(loop_path, kLoopMagic, kLoopVersion, "checkpoint");
  BinaryReader r(payload, loop_path);
  const int N = env.num_envs();
  state->step = r.Get<int64_t>();
  state->eval_index = r.Get<int64_t>();
  state->act_rng.set_state(r.Get<Rng::State>());
  r.GetArrayExact(state->episode_return.data(), N);
  env.Reset(0, &batch);  // shapes; every env state is overwritten below
  for (int i = 0; i < N; ++i) {
    envs::EnvState s;
    s.Deserialize(r);
    env.SetState(i, s);
    env.Observe(i, batch.obs.col(i).data());
  }
  const bool had_planner = r.Get<uint8_t>() != 0;
  if (had_planner != (planner != nullptr))
    Fail("{}: checkpoint {} planner state, method {} {} one", loop_path,
         had_planner ? "has" : "has no", method_name, planner ? "needs" : "has no");
  if (planner) planner->LoadState(r);
  state->stats.Load(r);
  state->iv.Load(r);
  if (r.Remaining()) Fail("{}: {} unexpected trailing bytes", loop_path, r.Remaining());
  AFB_CHECK_EQ(state->step, at, "checkpoint step");
}

}  // namespace

void SaveCheckpoint(const std::string& ckpt_dir, const LoopState& state, const sac::SacAgent& agent,
                    const envs::BatchedEnv& env, planners::Planner* planner,
                    reports::MetricSink& sink) {
  const int64_t step = state.step;
  agent.Save(AgentPath(ckpt_dir, step));
  BinaryWriter w;
  w.Put<int64_t>(step);
  w.Put<int64_t>(state.eval_index);
  w.Put(state.act_rng.state());
  w.PutArray(state.episode_return.data(), state.episode_return.size());
  for (int i = 0; i < env.num_envs(); ++i) env.GetState(i).Serialize(w);
  w.Put<uint8_t>(planner != nullptr);
  if (planner) planner->SaveState(w);
  state.stats.Save(w);
  state.iv.Save(w);
  const std::string loop_path = LoopPath(ckpt_dir, step);
  SaveBinaryFile(loop_path, kLoopMagic, kLoopVersion, w.bytes());
  sink.Flush();
  // the new generation must read back before the older one goes
  sac::SacAgent::VerifyCheckpoint(AgentPath(ckpt_dir, step));
  LoadBinaryFile(loop_path, kLoopMagic, kLoopVersion, "checkpoint");
  WriteFileAtomic(ckpt_dir + "/LATEST", std::to_string(step));
  PruneCheckpoints(ckpt_dir, step);
}

void LoopState::TrackEpisodes(const envs::StepBatch& batch, std::vector<uint8_t>* ended) {
  for (size_t i = 0; i < episode_return.size(); ++i) {
    episode_return[i] += batch.reward[i];
    (*ended)[i] = batch.terminated[i] || batch.truncated[i];
    if ((*ended)[i]) {
      iv.episode_return += episode_return[i];
      ++iv.episodes;
      episode_return[i] = 0;
    }
  }
}

bool ResumeOrStart(const OnlineConfig& config, LoopState* state, sac::SacAgent& agent,
                   envs::BatchedEnv& env, envs::StepBatch& batch, planners::Planner* planner) {
  if (ResumeNewestCheckpoint(config.run_dir + "/checkpoint", state, agent, env, batch, planner,
                             FindMethod(config.method).report_name)) {
    LogEvent(config.run_dir,
             fmt::format("resume step={} commit={}{}", state->step, config.commit, MachineField()));
    return true;
  }
  const int64_t finished = reports::LastEventStep(config.run_dir, "finish");
  if (finished >= config.total_steps) {
    state->step = finished;
    return true;
  }
  const int64_t saved = reports::LastEventStep(config.run_dir, "checkpoint");
  if (saved >= 0)
    Fail(
        "no checkpoint to resume from, though events.log records one at env step {}; its "
        "progress rows are kept: pass --overwrite to start the run again ({})",
        saved, config.run_dir);
  env.Reset(SeedFor(config.seed, "train"), &batch);
  LogEvent(config.run_dir, config.StartEvent());
  return false;
}

bool ResumeNewestCheckpoint(const std::string& ckpt_dir, LoopState* state, sac::SacAgent& agent,
                            envs::BatchedEnv& env, envs::StepBatch& batch,
                            planners::Planner* planner, const std::string& method_name) {
  const std::string latest_path = ckpt_dir + "/LATEST";
  // The newest generation LATEST names, else the ones before it, newest first.
  std::vector<int64_t> candidates;
  if (std::filesystem::exists(latest_path)) {
    const std::string latest = ReadFile(latest_path);
    int64_t at = -1;
    try {
      at = std::stoll(latest);
    } catch (const std::exception&) {
    }
    if (at >= 0) candidates.push_back(at);
    std::vector<int64_t> steps = CheckpointSteps(ckpt_dir);
    for (auto it = steps.rbegin(); it != steps.rend(); ++it)
      if (at < 0 || *it < at) candidates.push_back(*it);
    if (candidates.empty())
      Fail(
          "{}: corrupt checkpoint pointer '{}' and no checkpoint to fall back on; pass "
          "--overwrite to start again",
          latest_path, latest);
  }
  if (candidates.empty()) return false;
  std::string first_error;
  for (size_t k = 0; k < candidates.size(); ++k) {
    try {
      LoadCheckpoint(ckpt_dir, candidates[k], state, agent, env, batch, planner, method_name);
      return true;
    } catch (const std::exception& e) {
      if (first_error.empty()) first_error = e.what();
      if (k + 1 < candidates.size())
        std::fprintf(stderr,
                     "afbench: warning: checkpoint at step %lld cannot be read (%s); resuming "
                     "from the one at step %lld\n",
                     static_cast<long long>(candidates[k]), e.what(),
                     static_cast<long long>(candidates[k + 1]));
    }
  }
  Fail("cannot resume {}: {}", std::filesystem::path(ckpt_dir).parent_path().string(), first_error);
}

}  // namespace afb::online
