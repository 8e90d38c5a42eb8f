#include "algos/planners/tt_search.h"

#include <fmt/format.h>

#include <string_view>

#include "core/error.h"

namespace afb {

void TtSearch::Validate() const {
  for (const TtSearchField& f : kTtSearchFields) {
    const std::string_view key = f.key;
    if (key == "weight_bits") continue;  // every WeightFormat is one the planner has
    const int v = f.get(*this);
    if (key == "context_transitions") {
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

void TtSearch::CheckFits(int window, const std::string& model) const {
  if (context_transitions < 0 && horizon + 1 > window)
    Fail("{} holds {} transitions: horizon {} + 1 does not fit (--tt-horizon at most {})", model,
         window, horizon, window - 1);
  if (context_transitions >= 0 && context_transitions + horizon + 1 > window)
    Fail(
        "{} holds {} transitions: context {} + horizon {} + 1 = {} do not fit (--tt-context + "
        "--tt-horizon + 1 at most {}; --tt-context -1 takes what the window allows)",
        model, window, context_transitions, horizon, context_transitions + horizon + 1, window);
}

std::string TtSearch::Describe() const {
  return fmt::format(
      "beam {} x {}, horizon {}, context {}, replan every {}, top-k {}{}", beam_width, expansion,
      horizon, context_transitions < 0 ? std::string("max") : std::to_string(context_transitions),
      replan_every, top_k_state,
      weights == nn::WeightFormat::kFp32
          ? std::string()
          : fmt::format(", {} weights", nn::WeightFormatName(weights)));
}

namespace tt_fields {

int GetWeightBits(const TtSearch& s) {
  AFB_CHECK(s.weights != nn::WeightFormat::kBf16);  // bf16 is no run's setting (tt_search.h)
  return s.weights == nn::WeightFormat::kFp16 ? 16 : 32;
}

void SetWeightBits(TtSearch& s, int bits) {
  if (bits != 32 && bits != 16) Fail("--tt-weight-bits must be 32 or 16 (got {})", bits);
  s.weights = bits == 16 ? nn::WeightFormat::kFp16 : nn::WeightFormat::kFp32;
}

}  // namespace tt_fields

}  // namespace afb
