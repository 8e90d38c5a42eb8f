// nn_bench: the learner's hot paths. SAC update (obs 17, act 6, batch 256, 256-256 networks),
// with and without the guiding critic, one Linear layer at 256 x 256 x 256, and dropout masks.
// Counters: GFLOP/s = 2 * multiply-adds / second (GEMM work only). The onednn argument picks
// the matrix kernel (algos/nn/gemm.h: 1 = oneDNN's sgemm, the default; 0 = Eigen's), so both
// are timed in the same run.
// BM_Fp32Peak/threads:T: the machine's fp32 peak, the reference for "% of peak" (afbench bench).
//
//   build/<dir>/suite/bench/nn_bench --benchmark_format=json > reports/bench/nn_bench.json
#include <benchmark/benchmark.h>
#include <immintrin.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "algos/nn/gemm.h"
#include "algos/nn/layers.h"
#include "algos/sac/random_transitions.h"
#include "algos/sac/sac.h"
#include "core/malloc_config.h"

namespace {

using afb::nn::Mat;

// One gradient step on a fixed batch (sampling excluded; BM_Sac_TrainStep includes it).
afb::nn::GemmBackend Backend(int64_t onednn) {
  return onednn ? afb::nn::GemmBackend::kDnnl : afb::nn::GemmBackend::kEigen;
}

void RunSacUpdate(benchmark::State& state, afb::sac::GuideMode guide, bool sample) {
  if (!afb::nn::GemmBackendAvailable(Backend(state.range(1)))) {
    state.SkipWithError("this build has no oneDNN");
    return;
  }
  const afb::nn::ScopedGemmBackend gemm(Backend(state.range(1)));
  afb::sac::SacConfig cfg;
  cfg.obs_dim = 17;
  cfg.act_dim = 6;
  cfg.buffer_size = 100000;
  cfg.guide = guide;
  cfg.num_threads = int(state.range(0));
  afb::sac::SacAgent agent(cfg);
  afb::sac::AddRandomTransitions(&agent.buffer(), 100000, /*seed=*/1, 0.01);
  afb::sac::SacBatch batch;
  batch.Allocate(17, 6, cfg.batch_size);
  afb::Rng rng(2);
  agent.buffer().Sample(rng, &batch);
  for (int i = 0; i < 20; ++i) agent.Update(batch);  // warm-up outside the timed loop
  for (auto _ : state) {
    if (sample)
      benchmark::DoNotOptimize(agent.TrainStep());
    else
      benchmark::DoNotOptimize(agent.Update(batch));
  }
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * double(agent.UpdateMacs()) * 1e-9,
                                                 benchmark::Counter::kIsIterationInvariantRate);
  state.counters["updates/s"] =
      benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = double(cfg.num_threads);
}

void BM_Sac_Update(benchmark::State& state) {
  RunSacUpdate(state, afb::sac::GuideMode::kNone, false);
}
void BM_Sac_UpdateGuided(benchmark::State& state) {
  RunSacUpdate(state, afb::sac::GuideMode::kCritic, false);
}
void BM_Sac_TrainStep(benchmark::State& state) {
  RunSacUpdate(state, afb::sac::GuideMode::kNone, true);
}
BENCHMARK(BM_Sac_Update)
    ->ArgNames({"threads", "onednn"})
    ->ArgsProduct({{1, 2}, {1, 0}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Sac_UpdateGuided)
    ->ArgNames({"threads", "onednn"})
    ->ArgsProduct({{1, 2}, {1, 0}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Sac_TrainStep)
    ->ArgNames({"threads", "onednn"})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Linear (out 256, in 256) on a batch of 256: forward = 1 GEMM, backward = 2 GEMMs (dW, dx).
struct LinearFixture {
  afb::nn::ParamStore<float> ps;
  afb::nn::Linear<float> lin;
  Mat<float> x, y, dy, dx;
  LinearFixture() : lin(&ps, "fc", 256, 256) {
    ps.Allocate();
    afb::Rng rng(3);
    lin.Init(&ps, rng);
    x = Mat<float>::Random(256, 256);
    dy = Mat<float>::Random(256, 256);
    y.resize(256, 256);
    dx = Mat<float>::Zero(256, 256);
  }
};

void BM_Linear_Forward(benchmark::State& state) {
  Eigen::setNbThreads(1);
  if (!afb::nn::GemmBackendAvailable(Backend(state.range(0)))) {
    state.SkipWithError("this build has no oneDNN");
    return;
  }
  const afb::nn::ScopedGemmBackend gemm(Backend(state.range(0)));
  LinearFixture f;
  for (auto _ : state) {
    f.lin.Forward(f.ps, f.x, f.y);
    benchmark::DoNotOptimize(f.y.data());
  }
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * 256 * 256 * 256 * 1e-9,
                                                 benchmark::Counter::kIsIterationInvariantRate);
}
void BM_Linear_Backward(benchmark::State& state) {
  Eigen::setNbThreads(1);
  if (!afb::nn::GemmBackendAvailable(Backend(state.range(0)))) {
    state.SkipWithError("this build has no oneDNN");
    return;
  }
  const afb::nn::ScopedGemmBackend gemm(Backend(state.range(0)));
  LinearFixture f;
  for (auto _ : state) {
    f.lin.Backward(f.ps, f.x, f.dy, f.dx, &f.ps);
    benchmark::DoNotOptimize(f.dx.data());
  }
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * 2 * 256 * 256 * 256 * 1e-9,
                                                 benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_Linear_Forward)->ArgName("onednn")->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Linear_Backward)->ArgName("onednn")->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

// Dropout mask of one AFTT attention block (190 x 190 entries, p = 0.1), three ways in the same
// run: draw:0 the same decisions as nn::DropoutMask made one draw at a time (the plain loop),
// draw:1 nn::DropoutMask (buffered draws, vectorised comparisons, one stream), draw:2
// nn::DropoutMaskLanes (8 streams at once, what AFTT training uses). Counter: billions of mask
// entries per second.
//   nn_bench --benchmark_filter=BM_DropoutMask --benchmark_repetitions=3
void PlainDropoutMask(afb::Rng& rng, double p, float keep, float* mask, int64_t n) {
  const auto threshold = static_cast<uint32_t>(static_cast<uint64_t>(std::ldexp(p, 32)));
  int64_t i = 0;
  for (; i + 1 < n; i += 2) {
    const uint64_t r = rng.Next();
    mask[i] = static_cast<uint32_t>(r) < threshold ? 0.f : keep;
    mask[i + 1] = static_cast<uint32_t>(r >> 32) < threshold ? 0.f : keep;
  }
  if (i < n) mask[i] = static_cast<uint32_t>(rng.Next()) < threshold ? 0.f : keep;
}

void BM_DropoutMask(benchmark::State& state) {
  constexpr int64_t kEntries = 190 * 190;
  std::vector<float> mask(kEntries);
  afb::Rng rng(5);
  const float keep = 1.f / 0.9f;
  for (auto _ : state) {
    if (state.range(0) == 2)
      afb::nn::DropoutMaskLanes<float>(rng, 0.1, keep, mask.data(), kEntries);
    else if (state.range(0) == 1)
      afb::nn::DropoutMask<float>(rng, 0.1, keep, mask.data(), kEntries);
    else
      PlainDropoutMask(rng, 0.1, keep, mask.data(), kEntries);
    benchmark::DoNotOptimize(mask.data());
    benchmark::ClobberMemory();
  }
  state.counters["Gentries/s"] =
      benchmark::Counter(double(kEntries) * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_DropoutMask)->ArgName("draw")->Arg(2)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

// fp32 peak: kChains independent FMA chains, one vector register each, no loads or stores, so
// the loop is bound by the FMA units alone. Run on T threads at once (one per core), the
// counters of the threads add up: GFLOP/s is the machine's total at T threads.
#if defined(__AVX512F__)
using PeakVec = __m512;
constexpr int kPeakLanes = 16;
inline PeakVec PeakSet(float x) { return _mm512_set1_ps(x); }
inline PeakVec PeakFma(PeakVec a, PeakVec b, PeakVec c) { return _mm512_fmadd_ps(a, b, c); }
inline float PeakSum(PeakVec a) {
  alignas(64) float v[16];
  _mm512_store_ps(v, a);
  float s = 0;
  for (float x : v) s += x;
  return s;
}
#elif defined(__AVX2__) && defined(__FMA__)
using PeakVec = __m256;
constexpr int kPeakLanes = 8;
inline PeakVec PeakSet(float x) { return _mm256_set1_ps(x); }
inline PeakVec PeakFma(PeakVec a, PeakVec b, PeakVec c) { return _mm256_fmadd_ps(a, b, c); }
inline float PeakSum(PeakVec a) {
  alignas(32) float v[8];
  _mm256_store_ps(v, a);
  return v[0] + v[1] + v[2] + v[3] + v[4] + v[5] + v[6] + v[7];
}
#else
using PeakVec = float;
constexpr int kPeakLanes = 1;
inline PeakVec PeakSet(float x) { return x; }
inline PeakVec PeakFma(PeakVec a, PeakVec b, PeakVec c) { return std::fma(a, b, c); }
inline float PeakSum(PeakVec a) { return a; }
#endif

void BM_Fp32Peak(benchmark::State& state) {
  // 16 chains cover the FMA latency (4 cycles) on 2 FMA ports with room to spare and, with the
  // 2 constants, fit in the 32 zmm registers (AVX2: 12 chains + 2 in the 16 ymm registers).
  constexpr int kChains = kPeakLanes == 16 ? 16 : 12;
  constexpr int64_t kInner = 1 << 16;
  const PeakVec mul = PeakSet(0.9999999f), add = PeakSet(1e-7f);
  PeakVec acc[kChains];
  for (int k = 0; k < kChains; ++k) acc[k] = PeakSet(1.0f + 1e-3f * float(k));
  for (auto _ : state) {
    for (int64_t i = 0; i < kInner; ++i)
      for (int k = 0; k < kChains; ++k) acc[k] = PeakFma(acc[k], mul, add);
    for (int k = 0; k < kChains; ++k) benchmark::DoNotOptimize(acc[k]);
  }
  float sum = 0;
  for (int k = 0; k < kChains; ++k) sum += PeakSum(acc[k]);
  benchmark::DoNotOptimize(sum);
  // This thread's FLOPs; the threads' counters are summed, then divided by the wall time.
  const double flops = 2.0 * kPeakLanes * kChains * double(kInner) * double(state.iterations());
  state.counters["GFLOP/s"] = benchmark::Counter(flops * 1e-9, benchmark::Counter::kIsRate);
  state.counters["lanes"] = benchmark::Counter(kPeakLanes, benchmark::Counter::kAvgThreads);
}
BENCHMARK(BM_Fp32Peak)->Threads(1)->Threads(2)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  afb::ConfigureProcess();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
