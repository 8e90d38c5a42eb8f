// Dataset collectors: transitions per second of the D4RL recipes (datagen/).
//   ./build/release/suite/bench/datagen_bench --benchmark_format=json
#include <benchmark/benchmark.h>

#include "core/malloc_config.h"
#include "datagen/maze2d_recipe.h"

namespace {

// maze2d-large collection: controller + batched env stepping + array filling (no file I/O).
void BM_Maze2d_Collect(benchmark::State& state) {
  afb::data::Maze2dRecipe r;
  r.task = afb::FindTask("maze2d-large");
  r.size = 400000;
  r.num_envs = static_cast<int>(state.range(0));
  r.threads = static_cast<int>(state.range(1));
  r.progress = afb::ProgressBar::Mode::kNever;
  for (auto _ : state) benchmark::DoNotOptimize(afb::data::MakeMaze2dDataset(r).size);
  state.SetItemsProcessed(state.iterations() * r.size);
  state.counters["threads"] = static_cast<double>(r.threads);
}
BENCHMARK(BM_Maze2d_Collect)
    ->ArgNames({"envs", "threads"})
    ->Args({64, 1})
    ->Args({64, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  afb::ConfigureProcess();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
