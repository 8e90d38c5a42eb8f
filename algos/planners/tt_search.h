// AF-Guide[TT]'s search settings: the part of the TT planner's options (aftt_planner.h) that a
// preset and the --tt-* flags set, recorded in an af-guide-tt run's config.json ("tt_search").
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "algos/planners/aftt_planner.h"

namespace afb {

// AF-Guide[TT]'s beam-search settings: the part of planners::TtPlannerOptions a preset and the
// --tt-* flags of `train`, `run` and `sweep` set. The online loop forwards them to the planner
// and records them in an af-guide-tt run's config.json ("tt_search"); the defaults are the
// paper's (Faster-TT's beam_plan). Planning cost grows with beam x expansion x horizon and
// falls with replan_every (reports/bench/aftt.md).
struct TtSearch {
  int beam_width = 32;  // beams kept per imagined step
  int expansion = 2;    // candidates per beam and step
  int horizon = 5;      // imagined transitions
  // Past transitions in the prefix; -1: as many as the planner model's window allows.
  // context_transitions + horizon + 1 must fit the window (checked where the planner loads).
  int context_transitions = -1;
  int replan_every = 1;  // search every k-th env step; between searches follow the last plan
  int top_k_state = 10;  // state tokens sampled from the k most likely bins
  // The planner's weights in its products: 32 = fp32 (the trained weights as they are), 16 =
  // rounded to fp16 (half the bytes per pass, so the model fits L2: 1.7x faster planning; the
  // plans differ slightly, reports/results/tt-online/README.md).
  int weight_bits = 32;

  bool operator==(const TtSearch&) const = default;
  // Throws afb::Error naming the flag: every value 1 or more (context: 0 or more, or -1;
  // weight bits: 32 or 16), replan_every at most horizon (a plan holds horizon states to follow).
  void Validate() const;
  // "beam 4 x 1, horizon 2, context 2, replan every 2, top-k 10" (context "max" for -1), then
  // ", fp16 weights" when weight_bits is 16.
  std::string Describe() const;
};

// The settings by name: config.json / sweep.json key, CLI flag, member, help text.
struct TtSearchField {
  const char* key;
  const char* flag;
  int TtSearch::*member;
  const char* help;
};
inline constexpr std::array<TtSearchField, 7> kTtSearchFields = {{
    {"beam_width", "--tt-beam", &TtSearch::beam_width, "beams kept per imagined step"},
    {"expansion", "--tt-expansion", &TtSearch::expansion, "candidates per beam and step"},
    {"horizon", "--tt-horizon", &TtSearch::horizon, "imagined transitions per search"},
    {"context_transitions", "--tt-context", &TtSearch::context_transitions,
     "past transitions in the prefix (-1: as many as the model's window allows)"},
    {"replan_every", "--tt-replan-every", &TtSearch::replan_every,
     "search every k-th env step, following the last plan in between (at most the horizon)"},
    {"top_k_state", "--tt-top-k", &TtSearch::top_k_state,
     "state tokens sampled from the k most likely bins"},
    {"weight_bits", "--tt-weight-bits", &TtSearch::weight_bits,
     "planner weights in the products: 32 (fp32) or 16 (rounded to fp16, faster)"},
}};

// AF-Guide[TT]'s planner options for a run: every TtSearch field (weight_bits 16 = fp16
// weights) and the sampling seed SeedFor(run seed, "tt-search"); the rest as TtPlannerOptions
// defaults them.
planners::TtPlannerOptions TtPlannerOptionsFor(const TtSearch& search, int run_seed);

}  // namespace afb
