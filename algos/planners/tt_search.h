// AF-Guide[TT]'s search settings: the part of the TT planner's options (aftt_planner.h,
// TtPlannerOptions::search) that a preset and the --tt-* flags set, recorded in an af-guide-tt
// run's config.json ("tt_search").
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "algos/nn/packed_matrix.h"

namespace afb {

// AF-Guide[TT]'s beam-search settings: what a preset and the --tt-* flags of `train`, `run` and
// `sweep` set, held by planners::TtPlannerOptions as they are. An af-guide-tt run records them in
// its config.json ("tt_search"); the defaults are the paper's (Faster-TT's beam_plan). Planning
// cost grows with beam x expansion x horizon and falls with replan_every
// (reports/bench/aftt.md).
struct TtSearch {
  int beam_width = 32;  // beams kept per imagined step
  int expansion = 2;    // candidates per beam and step
  int horizon = 5;      // imagined transitions
  // Past transitions in the prefix; -1: as many as the planner model's window allows
  // (context_len - 1 - horizon). context_transitions + horizon + 1 must fit the window
  // (CheckFits, where the planner loads).
  int context_transitions = -1;
  // Search every k-th step per env (Faster-TT's plan_every); in between the goal is the next
  // state of the env's last best plan (at most horizon steps old). An episode start searches.
  int replan_every = 1;
  // State tokens sampled from the k most likely bins. UNCONFIRMED (Faster-TT samples actions,
  // k_obs 1): the only diversity among the beams.
  int top_k_state = 10;
  // How the planner stores the blocks' and heads' weight matrices for its products (a copy made
  // at construction; embeddings, LayerNorms and biases stay fp32, activations are fp32). fp32
  // is the model's own numbers; bf16 and fp16 halve what each pass reads (the model fits L2:
  // 1.7x faster planning) and round each weight by at most 2^-8 / 2^-11 relative (the plans
  // differ slightly, reports/results/tt-online/README.md). A run takes fp32 or fp16
  // (--tt-weight-bits 32 | 16); bf16 is for the benchmarks and tests.
  nn::WeightFormat weights = nn::WeightFormat::kFp32;

  bool operator==(const TtSearch&) const = default;
  // Throws afb::Error, one line "<what>: <valid range> (<flag>)": every value 1 or more
  // (context: 0 or more, or -1), replan_every at most horizon (a plan holds horizon states to
  // follow).
  void Validate() const;
  // Throws afb::Error naming the flags and the valid range when the prefix and the plan do not
  // fit a model window of `window` transitions; `model` names the model in the message ("the
  // hopper-medium tt planner's model").
  void CheckFits(int window, const std::string& model) const;
  // CheckFits, and top_k_state at most the model's `bins` per token: what `train`, `run` and
  // `sweep` check when they parse the flags, against the model they would pretrain.
  void CheckModel(int window, int bins, const std::string& model) const;
  // "beam 4 x 1, horizon 2, context 2, replan every 2, top-k 10" (context "max" for -1), then
  // ", fp16 weights" (", bf16 weights") when the weights are not fp32.
  std::string Describe() const;
};

// The settings by name: config.json / sweep.json key, CLI flag, help text, and the setting as
// the whole number the file and the flag hold (weight_bits: 32 = fp32, 16 = fp16).
struct TtSearchField {
  const char* key;
  const char* name;  // in messages: "beam width"
  const char* flag;
  const char* help;
  int (*get)(const TtSearch&);  // an internal error for bf16 weights, which have no number
  // A weight_bits value other than 32 or 16 is an afb::Error naming the flag.
  void (*set)(TtSearch&, int);
};

// The accessors of kTtSearchFields.
namespace tt_fields {
template <int TtSearch::*kMember>
int Get(const TtSearch& s) {
  return s.*kMember;
}
template <int TtSearch::*kMember>
void Set(TtSearch& s, int value) {
  s.*kMember = value;
}
int GetWeightBits(const TtSearch& s);
void SetWeightBits(TtSearch& s, int bits);
}  // namespace tt_fields

inline constexpr std::array<TtSearchField, 7> kTtSearchFields = {{
    {"beam_width", "beam width", "--tt-beam", "beams kept per imagined step",
     tt_fields::Get<&TtSearch::beam_width>, tt_fields::Set<&TtSearch::beam_width>},
    {"expansion", "expansion", "--tt-expansion", "candidates per beam and step",
     tt_fields::Get<&TtSearch::expansion>, tt_fields::Set<&TtSearch::expansion>},
    {"horizon", "horizon", "--tt-horizon", "imagined transitions per search",
     tt_fields::Get<&TtSearch::horizon>, tt_fields::Set<&TtSearch::horizon>},
    {"context_transitions", "context", "--tt-context",
     "past transitions in the prefix (-1: as many as the model's window allows)",
     tt_fields::Get<&TtSearch::context_transitions>,
     tt_fields::Set<&TtSearch::context_transitions>},
    {"replan_every", "replan every", "--tt-replan-every",
     "search every k-th env step, following the last plan in between (at most the horizon)",
     tt_fields::Get<&TtSearch::replan_every>, tt_fields::Set<&TtSearch::replan_every>},
    {"top_k_state", "top-k", "--tt-top-k", "state tokens sampled from the k most likely bins",
     tt_fields::Get<&TtSearch::top_k_state>, tt_fields::Set<&TtSearch::top_k_state>},
    {"weight_bits", "weight bits", "--tt-weight-bits",
     "planner weights in the products: 32 (fp32) or 16 (rounded to fp16, faster)",
     tt_fields::GetWeightBits, tt_fields::SetWeightBits},
}};

}  // namespace afb
