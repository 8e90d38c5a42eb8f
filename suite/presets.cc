#include "suite/presets.h"

#include <fmt/format.h>

#include "core/error.h"

namespace afb {

// The one table of budgets. quick: a 100k-step maze2d run took 11 (SAC) and 13 (AF-Guide)
// minutes on the 2-core VM at load 11, i.e. a fraction of a core
// (reports/results/run-quick-sample); from the benchmarked update cost (5.6 ms per SAC step, one
// every 5 env steps) an unloaded core needs about 3. antmaze gets twice the steps as the paper
// needs more there. Its 3000 pretraining updates are the paper's first planner checkpoint. smoke
// and quick run AF-Guide[TT] only when asked for, and then with the cheap search (presets.h).
const std::vector<Preset>& AllPresets() {
  static const std::vector<std::string> kWithoutTt = {"sac", "af-guide", "af-guide-sac",
                                                      "af-guide-imi"};
  // smoke and quick: the cheapest measured search, with the planner's weights rounded to fp16
  // (2.1x AF-Guide's wall time on halfcheetah-medium against 3.65x with fp32 weights,
  // reports/results/tt-online/README.md); paper: the paper's search on the trained fp32 weights.
  static const TtSearch kCheapTt = {.beam_width = 4,
                                    .expansion = 1,
                                    .horizon = 2,
                                    .context_transitions = 2,
                                    .replan_every = 2,
                                    .weights = nn::WeightFormat::kFp16};
  static const TtSearch kPaperTt = {};  // beam 32 x 2, horizon 5, context max, every step
  // clang-format off
  static const std::vector<Preset> presets = {
      // name, purpose, steps: locomotion, maze2d, antmaze; eval every, episodes; checkpoint every;
      // seeds; planner updates; default methods; AF-Guide[TT] search
      {"smoke", "CI and tests: seconds per method; the numbers mean nothing", 2000, 2000, 2000,
       500, 2, 500, 2, 200, kWithoutTt, kCheapTt},
      {"quick", "minutes per method on 2 cores; shows the trend", 100000, 100000, 200000,
       5000, 5, 25000, 3, 3000, kWithoutTt, kCheapTt},
      {"paper", "the paper's protocol (facts.md Part A)", 1000000, 1000000, 1000000, 10000, 10,
       50000, 4, 50000, {}, kPaperTt},
  };
  // clang-format on
  return presets;
}

const Preset& FindPreset(const std::string& name) {
  for (const Preset& p : AllPresets())
    if (p.name == name) return p;
  std::string known;
  for (const Preset& p : AllPresets()) known += (known.empty() ? "" : ", ") + p.name;
  Fail("unknown preset '{}'; known presets: {}", name, known);
}

int64_t PresetSteps(const Preset& preset, const TaskSpec& task) {
  if (task.family == "locomotion") return preset.steps_locomotion;
  if (task.family == "maze2d") return preset.steps_maze2d;
  if (task.family == "antmaze") return preset.steps_antmaze;
  Fail("task {} has family '{}', which no preset budgets", task.name, task.family);
}

std::string PresetTable() {
  std::string s = fmt::format("  {:<7} {:>10} {:>8} {:>8} {:>10} {:>8} {:>10} {:>5} {:>8}  {}\n",
                              "preset", "locomotion", "maze2d", "antmaze", "eval every", "episodes",
                              "checkpoint", "seeds", "planner", "purpose");
  for (const Preset& p : AllPresets())
    s += fmt::format("  {:<7} {:>10} {:>8} {:>8} {:>10} {:>8} {:>10} {:>5} {:>8}  {}\n", p.name,
                     p.steps_locomotion, p.steps_maze2d, p.steps_antmaze, p.eval_every,
                     p.eval_episodes, p.checkpoint_every, p.seeds, p.planner_updates, p.purpose);
  for (const Preset& p : AllPresets()) {
    std::string methods;
    for (const std::string& m : p.default_methods) methods += (methods.empty() ? "" : ",") + m;
    s += fmt::format("  {:<7} methods without --methods: {}\n", p.name,
                     methods.empty() ? "all" : methods);
  }
  for (const Preset& p : AllPresets())
    s += fmt::format("  {:<7} AF-Guide[TT] search (--tt-*): {}\n", p.name, p.tt_search.Describe());
  return s;
}

}  // namespace afb
