// What an env is, without its physics: dims, limits, timing, info rows.
#pragma once

#include <string>
#include <vector>

namespace afb::envs {

struct EnvSpec {
  std::string name;    // registry name: "halfcheetah", "maze2d-umaze", "antmaze-umaze"
  std::string family;  // "locomotion" | "maze2d" | "antmaze"
  int obs_dim = 0;
  int act_dim = 0;
  int max_episode_steps = 0;  // truncation limit
  int nq = 0;                 // MuJoCo generalized positions
  int nv = 0;                 // MuJoCo generalized velocities
  int frame_skip = 1;
  double timestep = 0.0;                  // MuJoCo timestep; env dt = timestep * frame_skip
  std::vector<std::string> reward_terms;  // rows of StepBatch::reward_terms; they sum to reward
  bool has_goal = false;                  // maze tasks: success and goal distance are meaningful
};

// Registry names of every env, in a fixed order.
const std::vector<std::string>& EnvNames();
// The spec of a named env (loads its model once); throws afb::Error listing the known names.
EnvSpec MakeEnvSpec(const std::string& name);

}  // namespace afb::envs
