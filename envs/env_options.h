// Per-family knobs of BatchedEnv. Defaults reproduce the D4RL envs the paper used.
#pragma once

#include <array>
#include <cstdint>
#include <optional>

namespace afb::envs {

// Where antmaze episodes start.
enum class AntStart {
  kFixed,           // D4RL default: the 'R' cell (world origin) + U(+-0.1) on every qpos
  kRandomFreeCell,  // D4RL non_zero_reset / "diverse" data: a uniform free cell (not the goal
                    // cell), xy = its center + U(0, 1) per axis, clamped at >= 0
};

// How the compiler's body inertias treat capsules (see UseLegacyCapsuleInertia).
enum class CapsuleInertia {
  kExact,   // MuJoCo 2.2's own: cylinder plus two hemispheres
  kLegacy,  // MuJoCo <= 2.1.1's (D4RL's and gym-era curves'): a cylinder of length 2h + r
};

struct EnvOptions {
  // Maze tasks: a fixed target xy in observation coordinates (maze2d: qpos frame, x <-> row;
  // antmaze: world xy). Unset: maze2d uses the 'G' cell point (r_G, c_G), antmaze samples near
  // the 'G' cell as D4RL's goal_sampler does. Ignored by locomotion envs.
  std::optional<std::array<double, 2>> goal;
  // Maze tasks: draw a new goal at every episode reset (D4RL antmaze v2_resets, maze2d
  // reset_target=True). Default: drawn once per Reset(seed) and kept across autoresets, as in
  // the v0/v1 envs whose goal is fixed per env instance. No effect when `goal` is set.
  bool resample_goal_each_episode = false;
  // antmaze: start mode (see AntStart).
  AntStart ant_start = AntStart::kFixed;
  // Maze tasks: end the episode (terminated) on the first step within 0.5 of the goal. Unset:
  // antmaze true (D4RL's eval flag, which the paper's envs set), maze2d false (v1 never ends
  // early; AF-Guide's "sparse" eval variant sets it true).
  std::optional<bool> terminate_at_goal;
  // Env i of the batch draws from SeedFor(seed, first_stream + i), so a single env built with
  // first_stream = k reproduces env k of a larger batch.
  uint64_t first_stream = 0;
  // Truncation limit override (0: the env's registered limit). Dataset generators that run one
  // continuous trajectory (maze2d, D4RL never resets the ball) pass a huge value. spec() reports
  // the limit in force.
  int max_episode_steps = 0;
  // OpenMP threads for Reset/Step; 0 = omp_get_max_threads() at call time.
  int num_threads = 0;
  // Body inertias of capsule geoms. The default is what MuJoCo 2.2 compiles; kLegacy reproduces
  // the dynamics of the MuJoCo versions D4RL's data was made with.
  CapsuleInertia capsule_inertia = CapsuleInertia::kExact;
};

}  // namespace afb::envs
