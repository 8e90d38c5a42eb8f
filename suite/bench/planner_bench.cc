// planner_bench: AFDT pretraining steps and per-env planning latency (algos/planners).
//
//   BM_Planner_TrainStep/threads:T      one AdamW update, batch 64, K 20, state dim 17,
//                                       3 blocks x 128 (the locomotion AFDT); GFLOP/s counter
//   BM_Planner_Plan/N/blocks/mode/T     Plan + Observe per env step in steady state (window
//                                       already sliding), mode 1 = incremental (exact KV
//                                       cache), 0 = recompute the window, 2 = approximate
//                                       sliding cache (opt-in); us_per_env counter
//   BM_Planner_StateSave/kind           one save of a 50k-update pretraining's training state
//                                       just before its end (five checkpoints held), kind 0 =
//                                       the locomotion AFDT, 1 = the default AFTT; MB counter
// Compare with suite/bench/afdt_torch.py (the same model in PyTorch), run right after.
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <memory>

#include "algos/planners/afdt_planner.h"
#include "algos/planners/afdt_trainer.h"
#include "algos/planners/aftt_trainer.h"
#include "algos/planners/pretrain_state.h"
#include "core/malloc_config.h"
#include "suite/bench/random_walk_view.h"

namespace afb::planners {
namespace {

void BM_Planner_TrainStep(benchmark::State& state) {
  PretrainConfig p;
  p.model.blocks = 3;
  p.rtg_scale = 1000;
  p.threads = int(state.range(0));
  p.shards = 2;
  AfdtTrainer trainer(RandomWalkView(), p);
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
  c.state_dim = kBenchStateDim;
  c.blocks = int(state.range(1));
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
  o.incremental = state.range(2) != 0;
  o.sliding_cache = state.range(2) == 2;
  o.threads = int(state.range(3));
  o.token_parts = int(state.range(4));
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

// The save of a trainer's state with five checkpoints of its weights, into the temp folder.
template <typename Trainer>
void SaveStateOf(Trainer& trainer, const std::string& config, benchmark::State& state) {
  trainer.Step();
  TrainProgress progress;
  const auto& ps = trainer.net().params();
  for (int64_t u : {3000, 5000, 10000, 15000, 30000})
    progress.checkpoints.push_back(
        {u, 1.0, 1.0, std::vector<float>(ps.params(), ps.params() + ps.size())});
  const std::string path =
      (std::filesystem::temp_directory_path() / "afb_bench_pretrain.afb.state").string();
  const PretrainStateId id{path, 1, config, "bench", "bench"};
  for (auto _ : state)
    SavePretrainState(
        id, 49999, [&](BinaryWriter* w) { trainer.SaveState(w); }, progress);
  state.counters["MB"] = double(std::filesystem::file_size(path)) * 1e-6;
  state.counters["params"] = double(ps.size());
  std::filesystem::remove(path);
}

void BM_Planner_StateSave(benchmark::State& state) {
  if (state.range(0) == 0) {
    PretrainConfig p;
    p.model.blocks = 3;
    p.rtg_scale = 1000;
    AfdtTrainer trainer(RandomWalkView(), p);
    SaveStateOf(trainer, p.Describe(), state);
  } else {
    TtPretrainConfig p;
    TtTrainer trainer(RandomWalkView(), p);
    SaveStateOf(trainer, p.Describe(), state);
  }
}
BENCHMARK(BM_Planner_StateSave)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("kind")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(5);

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
