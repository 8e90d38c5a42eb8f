// planner_bench: AFDT pretraining steps and per-env planning latency (algos/planners).
//
//   BM_Planner_TrainStep/threads:T      one AdamW update, batch 64, K 20, state dim 17,
//                                       3 blocks x 128 (the locomotion AFDT); GFLOP/s counter
//   BM_Planner_Plan/N/blocks/mode/T     Plan + Observe per env step in steady state (window
//                                       already sliding), mode 1 = incremental (exact KV
//                                       cache), 0 = recompute the window, 2 = approximate
//                                       sliding cache (opt-in); us_per_env counter
// Compare with suite/bench/afdt_torch.py (the same model in PyTorch), run right after.
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>

#include "algos/planners/afdt_planner.h"
#include "algos/planners/afdt_trainer.h"
#include "core/malloc_config.h"

namespace afb::planners {
namespace {

constexpr int kStateDim = 17;

// 200 trajectories x 200 steps of a random walk in 17 dims.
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

void BM_Planner_TrainStep(benchmark::State& state) {
  PretrainConfig p;
  p.model.blocks = 3;
  p.rtg_scale = 1000;
  p.threads = int(state.range(0));
  p.shards = 2;
  AfdtTrainer trainer(BenchView(), p);
  for (int i = 0; i < 3; ++i) trainer.Step();  // warm up: touch every buffer
  for (auto _ : state) benchmark::DoNotOptimize(trainer.Step());
  const double flops = 2.0 * double(trainer.MacsPerStep());
  state.counters["steps_per_s"] =
      benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["GFLOP/s"] =
      benchmark::Counter(flops * 1e-9 * double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Planner_TrainStep)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("threads")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(3.0);

void BM_Planner_Plan(benchmark::State& state) {
  const int N = int(state.range(0));
  AfdtConfig c;
  c.state_dim = kStateDim;
  c.blocks = int(state.range(1));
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
  o.incremental = state.range(2) != 0;
  o.sliding_cache = state.range(2) == 2;
  o.threads = int(state.range(3));
  o.token_parts = int(state.range(4));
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
    for (int i = 0; i < 3; ++i) obs[(t * 7 + i) % obs.size()] += 0.01f;  // vary the input
    if (++t % 1000 == 0) planner.Reset(all);                             // episodes of 1000 steps
  };
  for (int i = 0; i < 40; ++i) step();  // past K: the window slides from here on
  for (auto _ : state) step();
  state.counters["us_per_env"] =
      benchmark::Counter(double(state.iterations()) * N * 1e-6,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Planner_Plan)
    ->ArgNames({"N", "blocks", "incremental", "threads", "parts"})
    ->ArgsProduct({{1, 8, 64}, {1, 3}, {1}, {1, 2}, {1}})
    ->ArgsProduct({{1, 8}, {1, 3}, {0}, {1}, {1}})
    ->ArgsProduct({{1, 8, 64}, {3}, {2}, {1}, {1}})
    ->ArgsProduct({{1}, {3}, {1}, {1, 2}, {2}})  // one env's columns in two parts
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
