// tt_bench: AF-Guide[TT]'s planner (algos/planners/aftt_*) beside AFDT's, on the locomotion sizes
// (state dim 17, so 19 tokens per transition).
//
//   BM_Tt_TrainStep/threads:T             one AdamW update, batch 64, 10 transitions (189
//                                         tokens), 4 layers x 4 heads x 128; GFLOP/s counter
//   BM_Tt_Plan/N/beam/expand/horizon/T/R/X/W  Plan + Observe per env step in steady state
//                                         (history full), searching every R-th step with X past
//                                         transitions (-1: as many as fit), weights stored as W
//                                         (0 fp32, 1 bf16, 2 fp16); us_per_env and
//                                         tokens_per_env (averaged over R steps) counters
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

namespace afb::planners {
namespace {

constexpr int kStateDim = 17;

// 200 trajectories x 200 steps of a random walk in 17 dims, rewards in [0, 1).
const data::ActionFreeView& BenchView() {
  static const data::ActionFreeView view = [] {
    data::OfflineDataset d;
    d.obs_dim = kStateDim;
    d.act_dim = 1;
    Rng rng(1);
    for (int j = 0; j < 200; ++j) {
      std::vector<float> s(kStateDim, 0.f);
      for (int t = 0; t < 200; ++t) {
        for (float& x : s) x += 0.1f * float(rng.Normal());
        d.observations.insert(d.observations.end(), s.begin(), s.end());
        d.actions.push_back(0);
        d.rewards.push_back(float(rng.Uniform()));
        d.terminals.push_back(0);
        d.timeouts.push_back(t == 199);
      }
    }
    d.size = int64_t(d.rewards.size());
    return data::ActionFreeView(std::move(d));
  }();
  return view;
}

void BM_Tt_TrainStep(benchmark::State& state) {
  TtPretrainConfig p;
  p.threads = int(state.range(0));
  TtTrainer trainer(BenchView(), p);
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
    c.state_dim = kStateDim;
    auto n = std::make_shared<TtNet<float>>(c);
    n->Init(3);
    return n;
  }();
  return net;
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
  const TtTokens tok = TokenizeView(BenchView(), 100, 0.99);
  TtPlanner planner(
      BenchTtNet(), tok.disc,
      std::vector<float>(BenchView().state_std().begin(), BenchView().state_std().end()), o);
  planner.Allocate(N);
  Rng rng(5);
  std::vector<float> obs(size_t(kStateDim) * N), goal(obs.size()), reward(N, 0.5f);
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
  const int M = kStateDim + 2;
  const int context =
      o.search.context_transitions < 0 ? 10 - 1 - o.search.horizon : o.search.context_transitions;
  const double beam_tokens =
      double(o.search.horizon) * o.search.beam_width * o.search.expansion * M -
      double(o.search.beam_width) * o.search.expansion;
  state.counters["tokens_per_env"] =
      (beam_tokens + context * M + kStateDim + 2) / double(o.search.replan_every);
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
  c.state_dim = kStateDim;
  c.blocks = 3;
  auto net = std::make_shared<AfdtNet<float>>(c);
  net->Init(3);
  PlannerStats s;
  s.state_mean.assign(kStateDim, 0.f);
  s.state_std.assign(kStateDim, 1.f);
  s.delta_mean.assign(kStateDim, 0.f);
  s.delta_std.assign(kStateDim, 0.1f);
  s.rtg_target = 3600;
  s.rtg_scale = 1000;
  AfdtPlannerOptions o;
  o.threads = int(state.range(1));
  AfdtPlanner planner(net, s, o);
  planner.Allocate(N);
  Rng rng(5);
  std::vector<float> obs(size_t(kStateDim) * N), goal(obs.size()), reward(N, 1.f);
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
