// tt_bench: AF-Guide[TT]'s planner (algos/planners/aftt_*) beside AFDT's, on the locomotion sizes
// (state dim 17, so 19 tokens per transition).
//
//   BM_Tt_TrainStep/threads:T             one AdamW update, batch 64, 10 transitions (189
//                                         tokens), 4 layers x 4 heads x 128; GFLOP/s counter
//   BM_Tt_Plan/N/beam/expand/horizon/T/R/X/W  Plan + Observe per env step in steady state
//                                         (history full), searching every R-th step with X past
//                                         transitions (-1: as many as fit), weights stored as W
//                                         (0 fp32, 1 bf16, 2 fp16); us_per_env,
//                                         tokens_per_env (averaged over R steps) and GFLOP/s
//                                         (PlanMacs: products, attention, heads) counters
//   BM_Afdt_Plan/N/threads                the AFDT planner (3 blocks, exact KV cache) in the
//                                         same process, for the side-by-side table
// reports/bench/aftt.md holds the numbers and the command.
#include <benchmark/benchmark.h>

#include <array>
#include <memory>

#include "algos/planners/afdt_planner.h"
#include "algos/planners/aftt_planner.h"
#include "algos/planners/aftt_trainer.h"
#include "core/malloc_config.h"
#include "suite/bench/random_walk_view.h"

namespace afb::planners {
namespace {

void BM_Tt_TrainStep(benchmark::State& state) {
  TtPretrainConfig p;
  p.threads = int(state.range(0));
  TtTrainer trainer(RandomWalkView(), p);
  for (int i = 0; i < 2; ++i) trainer.Step();  // warm up: touch every buffer
  for (auto _ : state) benchmark::DoNotOptimize(trainer.Step());
  state.counters["steps_per_s"] =
      benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["GFLOP/s"] =
      benchmark::Counter(2.0 * double(trainer.MacsPerStep()) * 1e-9 * double(state.iterations()),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Tt_TrainStep)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("threads")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(5.0);

// A trained-looking model is not needed for timing: the work per plan does not depend on the
// weights (every beam samples and feeds the same number of tokens).
std::shared_ptr<const TtNet<float>> BenchTtNet() {
  static const auto net = [] {
    TtConfig c;
    c.state_dim = kBenchStateDim;
    auto n = std::make_shared<TtNet<float>>(c);
    n->Init(3);
    return n;
  }();
  return net;
}

// Multiply-adds of one search for one env with a full history of `context` transitions: every
// fed token's products (query/key/value, projection, MLP), the attention over the keys it reads
// (scores and values: its prefix, its ancestors' and its own tokens), and the heads.
double PlanMacs(const TtConfig& c, const TtSearch& s, int context) {
  const double C = c.hidden, V = c.bins, L = c.layers;
  const int D = c.state_dim, M = c.transition_dim(), KC = D + 1;
  const double products = L * 12 * C * C;
  auto attention = [&](int keys) { return L * 2 * C * keys; };
  double macs = 0;
  // prefix: history + s_t and r_t (token p reads p + 1 keys), then V_t; three heads
  const int P0 = context * M + D;
  for (int p = 0; p <= P0; ++p) macs += products + attention(p + 1);
  macs += products + attention(P0 + 1) + 3 * C * V;
  // beams: step h, token k of every candidate (the last value is not fed)
  const int pre = (context + 1) * M;
  const double BE = double(s.beam_width) * s.expansion;
  for (int h = 1; h <= s.horizon; ++h)
    for (int k = 0; k < M; ++k) {
      if (k == M - 1 && h == s.horizon) break;
      const int keys = pre + (h - 1) * KC + (k < M - 1 ? k + 1 : k);
      macs += BE * (products + attention(keys) + C * V);
    }
  return macs;
}

void BM_Tt_Plan(benchmark::State& state) {
  const int N = int(state.range(0));
  TtPlannerOptions o;
  o.search.beam_width = int(state.range(1));
  o.search.expansion = int(state.range(2));
  o.search.horizon = int(state.range(3));
  o.threads = int(state.range(4));
  o.search.replan_every = int(state.range(5));
  o.search.context_transitions = int(state.range(6));
  o.search.weights = std::array{nn::WeightFormat::kFp32, nn::WeightFormat::kBf16,
                                nn::WeightFormat::kFp16}[state.range(7)];
  const TtTokens tok = TokenizeView(RandomWalkView(), 100, 0.99);
  TtPlanner planner(
      BenchTtNet(), tok.disc,
      std::vector<float>(RandomWalkView().state_std().begin(), RandomWalkView().state_std().end()),
      o);
  planner.Allocate(N);
  Rng rng(5);
  std::vector<float> obs(size_t(kBenchStateDim) * N), goal(obs.size()), reward(N, 0.5f);
  for (float& x : obs) x = float(rng.Normal());
  int64_t t = 0;
  auto step = [&] {
    planner.Plan(obs.data(), goal.data());
    planner.Observe(obs.data(), reward.data());
    for (int i = 0; i < 3; ++i) obs[(t * 7 + i) % obs.size()] += 0.01f;  // vary the input
    ++t;
  };
  for (int i = 0; i < 6; ++i) step();  // history full from here on
  for (auto _ : state) step();
  state.counters["us_per_env"] =
      benchmark::Counter(double(state.iterations()) * N * 1e-6,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  // tokens through the network per env step: the beams' (the last value is not fed) and the
  // prefix's (full history + s_t, then r_t and V_t)
  const int M = kBenchStateDim + 2;
  const int context =
      o.search.context_transitions < 0 ? 10 - 1 - o.search.horizon : o.search.context_transitions;
  const double beam_tokens =
      double(o.search.horizon) * o.search.beam_width * o.search.expansion * M -
      double(o.search.beam_width) * o.search.expansion;
  state.counters["tokens_per_env"] =
      (beam_tokens + context * M + kBenchStateDim + 2) / double(o.search.replan_every);
  // counted arithmetic per env step (a search every replan_every steps), all envs
  const double flops =
      2 * PlanMacs(BenchTtNet()->config(), o.search, context) / double(o.search.replan_every) * N;
  state.counters["GFLOP/s"] =
      benchmark::Counter(flops * 1e-9 * double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Tt_Plan)
    ->ArgNames({"N", "beam", "expand", "horizon", "threads", "replan", "context", "weights"})
    ->ArgsProduct({{1, 8}, {32}, {2}, {5}, {1, 2}, {1}, {-1}, {0}})    // the paper's (Faster-TT's)
    ->ArgsProduct({{1}, {32}, {2}, {5}, {1}, {5}, {-1}, {0}})          // ... every 5th step
    ->ArgsProduct({{1, 8}, {8}, {2}, {3}, {1, 2}, {1}, {-1}, {0}})     // a cheaper beam
    ->ArgsProduct({{1}, {8}, {2}, {3}, {1}, {3}, {-1, 2}, {0}})        // ... every 3rd step
    ->ArgsProduct({{1, 8}, {4}, {1}, {2}, {1}, {1}, {-1}, {0}})        // cheaper still
    ->ArgsProduct({{1}, {4}, {1}, {2}, {1}, {2}, {-1, 2}, {0, 1, 2}})  // the quick preset's
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_Afdt_Plan(benchmark::State& state) {
  const int N = int(state.range(0));
  AfdtConfig c;
  c.state_dim = kBenchStateDim;
  c.blocks = 3;
  auto net = std::make_shared<AfdtNet<float>>(c);
  net->Init(3);
  PlannerStats s;
  s.state_mean.assign(kBenchStateDim, 0.f);
  s.state_std.assign(kBenchStateDim, 1.f);
  s.delta_mean.assign(kBenchStateDim, 0.f);
  s.delta_std.assign(kBenchStateDim, 0.1f);
  s.rtg_target = 3600;
  s.rtg_scale = 1000;
  AfdtPlannerOptions o;
  o.threads = int(state.range(1));
  AfdtPlanner planner(net, s, o);
  planner.Allocate(N);
  Rng rng(5);
  std::vector<float> obs(size_t(kBenchStateDim) * N), goal(obs.size()), reward(N, 1.f);
  for (float& x : obs) x = float(rng.Normal());
  std::vector<uint8_t> all(N, 1);
  int64_t t = 0;
  auto step = [&] {
    planner.Plan(obs.data(), goal.data());
    planner.Observe(obs.data(), reward.data());
    for (int i = 0; i < 3; ++i) obs[(t * 7 + i) % obs.size()] += 0.01f;
    if (++t % 1000 == 0) planner.Reset(all);
  };
  for (int i = 0; i < 40; ++i) step();  // past K: the window slides from here on
  for (auto _ : state) step();
  state.counters["us_per_env"] =
      benchmark::Counter(double(state.iterations()) * N * 1e-6,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Afdt_Plan)
    ->ArgNames({"N", "threads"})
    ->ArgsProduct({{1, 8}, {1, 2}})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

}  // namespace
}  // namespace afb::planners

int main(int argc, char** argv) {
  afb::ConfigureMalloc();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
