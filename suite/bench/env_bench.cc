// env_bench: BatchedEnv throughput beside a bare mj_step loop on the same model.
//
//   BM_Env_Step/<env>/num_envs:N/threads:T   BatchedEnv::Step on N envs with T OpenMP threads
//   BM_Env_BareMjStep/<env>/num_envs:N       the same N mjData stepped frame_skip times each
//                                            with the same controls, no env logic, one thread
// items_per_second = env steps per second (one env step = frame_skip mj_steps) in both, so the
// ratio Step / Bare is the env layer's efficiency. Setup and warm-up stay outside the timed loop.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "envs/env.h"

namespace afb::envs {
namespace {

const char* const kEnvs[] = {"halfcheetah", "hopper", "walker2d", "maze2d-medium",
                             "antmaze-medium"};
constexpr int kActionSets = 16;

// kActionSets random action matrices (act_dim x N), cycled by both benchmarks.
std::vector<Eigen::MatrixXf> MakeActions(int act_dim, int n) {
  Rng rng(2024);
  std::vector<Eigen::MatrixXf> out(kActionSets, Eigen::MatrixXf(act_dim, n));
  for (Eigen::MatrixXf& a : out)
    for (int k = 0; k < a.size(); ++k) a.data()[k] = static_cast<float>(rng.Uniform(-1, 1));
  return out;
}

void BM_Env_Step(benchmark::State& state, std::string name) {
  const int n = static_cast<int>(state.range(0));
  EnvOptions options;
  options.num_threads = static_cast<int>(state.range(1));
  BatchedEnv env(name, n, options);
  StepBatch batch = env.MakeBatch();
  env.Reset(1, &batch);
  const std::vector<Eigen::MatrixXf> actions = MakeActions(env.spec().act_dim, n);
  // warm-up: touch every buffer and reach typical contact states
  for (int t = 0; t < 50; ++t) env.Step(actions[t % kActionSets], &batch);
  int t = 0;
  for (auto _ : state) {
    env.Step(actions[t++ % kActionSets], &batch);
    benchmark::DoNotOptimize(batch.obs.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["diverged"] = batch.diverged.sum();
}

void BM_Env_BareMjStep(benchmark::State& state, std::string name) {
  const int n = static_cast<int>(state.range(0));
  BatchedEnv env(name, 1);  // for its model only
  const mjModel* m = env.model();
  const int frame_skip = env.spec().frame_skip;
  std::vector<DataPtr> datas;
  for (int i = 0; i < n; ++i) {
    datas.emplace_back(mj_makeData(m));
    mj_forward(m, datas.back().get());
  }
  const std::vector<Eigen::MatrixXf> actions = MakeActions(m->nu, n);
  // ctrl as the env would write it: affine map of [-1, 1] onto ctrlrange
  auto write_ctrl = [m](const float* a, mjData* d) {
    for (int j = 0; j < m->nu; ++j) {
      const double lo = m->actuator_ctrlrange[2 * j], hi = m->actuator_ctrlrange[2 * j + 1];
      d->ctrl[j] = 0.5 * (lo + hi) + a[j] * 0.5 * (hi - lo);
    }
  };
  int t = 0;
  for (int w = 0; w < 50; ++w, ++t)
    for (int i = 0; i < n; ++i) {
      write_ctrl(actions[t % kActionSets].col(i).data(), datas[i].get());
      for (int k = 0; k < frame_skip; ++k) mj_step(m, datas[i].get());
    }
  for (auto _ : state) {
    const Eigen::MatrixXf& a = actions[t++ % kActionSets];
    for (int i = 0; i < n; ++i) {
      write_ctrl(a.col(i).data(), datas[i].get());
      for (int k = 0; k < frame_skip; ++k) mj_step(m, datas[i].get());
    }
    benchmark::DoNotOptimize(datas[0]->qpos);
  }
  state.SetItemsProcessed(state.iterations() * n);
}

void RegisterAll() {
  for (const char* name : kEnvs) {
    benchmark::RegisterBenchmark(("BM_Env_BareMjStep/" + std::string(name)).c_str(),
                                 BM_Env_BareMjStep, std::string(name))
        ->ArgName("num_envs")
        ->Arg(1)
        ->Arg(8)
        ->Arg(64)
        ->UseRealTime();
    benchmark::RegisterBenchmark(("BM_Env_Step/" + std::string(name)).c_str(), BM_Env_Step,
                                 std::string(name))
        ->ArgNames({"num_envs", "threads"})
        ->ArgsProduct({{1, 8, 64}, {1, 2}})
        ->UseRealTime();
  }
}

}  // namespace
}  // namespace afb::envs

int main(int argc, char** argv) {
  afb::envs::RegisterAll();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
