// Budget presets for `afbench run --preset`: how many env steps, evaluations, seeds and planner
// pretraining updates a comparison gets (facts.md Part A). The numbers live in one table in
// presets.cc; `afbench list` prints it and the README repeats it.
//
//   smoke  CI and tests: seconds per method, numbers mean nothing
//   quick  the default: minutes per method on two cores, curves show a trend
//   paper  the paper's protocol: 1M env steps, eval every 10k with 10 episodes, 4 seeds,
//          50k planner pretraining updates, the paper's beam search for AF-Guide[TT]
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "algos/planners/tt_search.h"
#include "datasets/tasks.h"

namespace afb {

struct Preset {
  std::string name;     // "smoke" | "quick" | "paper"
  std::string purpose;  // one line for `afbench list`
  // Env steps per run, by task family.
  int64_t steps_locomotion = 0, steps_maze2d = 0, steps_antmaze = 0;
  int64_t eval_every = 0;        // env steps between evaluations
  int eval_episodes = 0;         // deterministic episodes per evaluation
  int64_t checkpoint_every = 0;  // env steps between resume checkpoints
  int seeds = 0;                 // default seeds 0 .. seeds-1
  int64_t planner_updates = 0;   // AFDT / AF-Imitation pretraining updates
  // Methods `run` runs without --methods (CLI names; empty = every method this build has).
  // smoke and quick leave AF-Guide[TT] out: its planner's pretraining alone takes longer than
  // the other methods' runs, and its run about 2x AF-Guide's; `--methods all` includes it.
  std::vector<std::string> default_methods;
  // AF-Guide[TT]'s beam search (the --tt-* flags override it): paper = the paper's, on fp32
  // weights; smoke and quick = the cheapest measured setting (beam 4 x 1, horizon 2, 2 past
  // transitions, a search every 2nd step) on weights rounded to fp16 (presets.cc says why).
  TtSearch tt_search;
};

// smoke, quick, paper.
const std::vector<Preset>& AllPresets();
// By name; throws afb::Error listing the known presets.
const Preset& FindPreset(const std::string& name);
// The preset's env steps for a task's family.
int64_t PresetSteps(const Preset& preset, const TaskSpec& task);
// The preset table as aligned text lines (for `afbench list`).
std::string PresetTable();

}  // namespace afb
