#include "algos/planners/tt_search.h"

#include <fmt/format.h>

#include "core/error.h"
#include "core/rng.h"

namespace afb {

void TtSearch::Validate() const {
  for (const TtSearchField& f : kTtSearchFields) {
    const int v = this->*f.member;
    if (f.member == &TtSearch::weight_bits) {
      if (v != 32 && v != 16) Fail("{} must be 32 or 16 (got {})", f.flag, v);
    } else if (f.member == &TtSearch::context_transitions) {
      if (v < -1)
        Fail("{} must be 0 or more, or -1 for as many as the planner's window allows (got {})",
             f.flag, v);
    } else if (v < 1) {
      Fail("{} must be 1 or more (got {})", f.flag, v);
    }
  }
  if (replan_every > horizon)
    Fail(
        "--tt-replan-every ({}) must be at most --tt-horizon ({}): between searches the goals "
        "are the last plan's states, and a plan holds horizon of them",
        replan_every, horizon);
}

std::string TtSearch::Describe() const {
  return fmt::format(
      "beam {} x {}, horizon {}, context {}, replan every {}, top-k {}{}", beam_width, expansion,
      horizon, context_transitions < 0 ? std::string("max") : std::to_string(context_transitions),
      replan_every, top_k_state, weight_bits == 16 ? ", fp16 weights" : "");
}

planners::TtPlannerOptions TtPlannerOptionsFor(const TtSearch& s, int run_seed) {
  planners::TtPlannerOptions o;
  o.beam_width = s.beam_width;
  o.expansion = s.expansion;
  o.horizon = s.horizon;
  o.context_transitions = s.context_transitions;
  o.replan_every = s.replan_every;
  o.top_k_state = s.top_k_state;
  o.weights = s.weight_bits == 16 ? nn::WeightFormat::kFp16 : nn::WeightFormat::kFp32;
  o.seed = SeedFor(uint64_t(run_seed), "tt-search");
  return o;
}

}  // namespace afb
