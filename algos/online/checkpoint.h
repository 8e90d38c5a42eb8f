// The loop's state between env steps, and its checkpoints. A checkpoint generation at env step
// k is <run>/checkpoint/agent-k.bin (the agent: networks, optimisers, replay buffer) and
// loop-k.bin (this state, every training env's physics state and the planner's state);
// LATEST names the newest generation, and the one before it is kept (run_folder.h). Resuming
// from one gives bitwise the numbers of a run that was never stopped.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "algos/sac/sac.h"
#include "core/binary_io.h"
#include "core/rng.h"

namespace afb::envs {
class BatchedEnv;
struct StepBatch;
}  // namespace afb::envs
namespace afb::planners {
class Planner;
}
namespace afb::reports {
class MetricSink;
}

namespace afb::online {

struct OnlineConfig;

// Averages of the update statistics since the last log.
struct TrainStats {
  double critic = 0, actor = 0, alpha = 0, q = 0, guide = 0, guide_q = 0;
  int64_t n = 0;
  void Save(BinaryWriter& w) const {
    for (double v : {critic, actor, alpha, q, guide, guide_q}) w.Put<double>(v);
    w.Put<int64_t>(n);
  }
  void Load(BinaryReader& r) {
    for (double* v : {&critic, &actor, &alpha, &q, &guide, &guide_q}) *v = r.Get<double>();
    n = r.Get<int64_t>();
  }
  void Add(const sac::SacStats& s) {
    critic += s.critic_loss;
    actor += s.actor_loss;
    alpha += s.alpha;
    q += s.q_mean;
    guide += s.guide_loss;
    guide_q += s.guide_q_mean;
    ++n;
  }
};

// Sums since the last progress row: guiding rewards, ended training episodes, phase times.
struct IntervalStats {
  double guide_reward = 0, episode_return = 0;
  int64_t env_steps = 0, episodes = 0;
  double env_s = 0, planner_s = 0, planner_wait_s = 0, update_s = 0;
  void Save(BinaryWriter& w) const {
    for (double v : {guide_reward, episode_return, env_s, planner_s, planner_wait_s, update_s})
      w.Put<double>(v);
    w.Put<int64_t>(env_steps);
    w.Put<int64_t>(episodes);
  }
  void Load(BinaryReader& r) {
    for (double* v :
         {&guide_reward, &episode_return, &env_s, &planner_s, &planner_wait_s, &update_s})
      *v = r.Get<double>();
    env_steps = r.Get<int64_t>();
    episodes = r.Get<int64_t>();
  }
};

// What the loop carries from one env step to the next, besides the agent, the envs and the
// planner.
struct LoopState {
  LoopState(int num_envs, uint64_t action_seed)
      : act_rng(action_seed), episode_return(size_t(num_envs), 0.0) {}
  int64_t step = 0;                    // env steps taken
  int64_t eval_index = 0;              // evaluations done
  Rng act_rng;                         // exploration: random and policy samples
  std::vector<double> episode_return;  // (N) of each training env's running episode
  TrainStats stats;                    // update statistics since the last progress row
  IntervalStats iv;                    // sums since the last progress row

  // After an env step: its rewards join the running episodes, ended[i] says whether env i's
  // ended (terminated or truncated), and an ended episode's return goes to iv.
  void TrackEpisodes(const envs::StepBatch& batch, std::vector<uint8_t>* ended);
};

// Writes the generation at state.step (progress.csv flushed with it), reads it back, then points
// LATEST at it and drops generations older than the previous one. The planner (nullptr: none)
// must be idle.
void SaveCheckpoint(const std::string& ckpt_dir, const LoopState& state, const sac::SacAgent& agent,
                    const envs::BatchedEnv& env, planners::Planner* planner,
                    reports::MetricSink& sink);

// The loop's start: resumed from the run folder's newest checkpoint (ResumeNewestCheckpoint;
// true, events.log says "resume"), or every training env reset from the run seed (false,
// events.log gets the start line). A folder without checkpoints whose events.log says it
// finished (a committed folder) is finished: true, with state->step at its finish step and
// nothing written. One without checkpoints whose events.log records some is refused: starting
// over would replace its progress rows.
bool ResumeOrStart(const OnlineConfig& config, LoopState* state, sac::SacAgent& agent,
                   envs::BatchedEnv& env, envs::StepBatch& batch, planners::Planner* planner);

// Resumes from the newest generation that reads back (LATEST's, else an older complete one, with
// a warning line on stderr): the agent, `state`, every env (and `batch`'s observations) and the
// planner. False when the folder has no checkpoint; an error when none can be read.
// method_name names the method in the error for a checkpoint with or without planner state.
bool ResumeNewestCheckpoint(const std::string& ckpt_dir, LoopState* state, sac::SacAgent& agent,
                            envs::BatchedEnv& env, envs::StepBatch& batch,
                            planners::Planner* planner, const std::string& method_name);

}  // namespace afb::online
