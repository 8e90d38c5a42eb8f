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
        Fail(
            "{} {} is out of range: 0 or more, or -1 for as many past transitions as the "
            "planner's window allows ({})",
            f.name, v, f.flag);
    } else if (key == "replan_every") {
      if (v < 1 || v > horizon)
        Fail(
            "{} {} is out of range: 1 to the horizon, {}, since between searches the goals are "
            "the last plan's states and a plan holds horizon of them ({})",
            f.name, v, horizon, f.flag);
    } else if (v < 1) {
      Fail("{} {} is out of range: 1 or more ({})", f.name, v, f.flag);
    }
  }
}

void TtSearch::CheckFits(int window, const std::string& model) const {
  if (context_transitions < 0 && horizon + 1 > window)
    Fail("horizon {} does not fit {}'s window of {} transitions (horizon + 1): 1 to {} ({})",
         horizon, model, window, window - 1, "--tt-horizon");
  if (context_transitions >= 0 && context_transitions + horizon + 1 > window)
    Fail(
        "context {} + horizon {} + 1 = {} transitions do not fit {}'s window of {}: context + "
        "horizon at most {}, or context -1 for what the window allows (--tt-context, "
        "--tt-horizon)",
        context_transitions, horizon, context_transitions + horizon + 1, model, window, window - 1);
}

void TtSearch::CheckModel(int window, int bins, const std::string& model) const {
  CheckFits(window, model);
  if (top_k_state > bins)
    Fail("top-k {} is out of range: 1 to {}'s {} bins per token (--tt-top-k)", top_k_state, model,
         bins);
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
  if (bits != 32 && bits != 16)
    Fail("weight bits {} is out of range: 32 (fp32) or 16 (fp16) (--tt-weight-bits)", bits);
  s.weights = bits == 16 ? nn::WeightFormat::kFp16 : nn::WeightFormat::kFp32;
}

}  // namespace tt_fields

}  // namespace afb
