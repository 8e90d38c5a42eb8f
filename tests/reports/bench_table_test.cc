#include "reports/bench_table.h"

#include <gtest/gtest.h>

#include <string>

#include "core/error.h"

namespace afb::reports {
namespace {

// One Google Benchmark iteration entry.
std::string Entry(const std::string& run_name, int rep, double real_time, const std::string& unit,
                  const std::string& counters) {
  return "{\"name\": \"" + run_name + "\", \"run_name\": \"" + run_name +
         "\", \"run_type\": \"iteration\", \"repetitions\": 3, \"repetition_index\": " +
         std::to_string(rep) +
         ", \"threads\": 1, \"iterations\": 10, \"real_time\": " + std::to_string(real_time) +
         ", \"cpu_time\": 1.0, \"time_unit\": \"" + unit + "\"" +
         (counters.empty() ? "" : ", " + counters) + "}";
}

std::string Doc(const std::vector<std::string>& entries) {
  std::string s = "{\"context\": {}, \"benchmarks\": [";
  for (size_t i = 0; i < entries.size(); ++i) s += (i ? ", " : "") + entries[i];
  return s + "]}";
}

BenchContext Context() {
  BenchContext c;
  c.command = "./afbench bench --suites env,sac";
  c.date_utc = "2026-12-14 10:00 UTC";
  c.commit = "abcdef123456";
  c.machine = "Test CPU (2 cores), AVX-512";
  c.load_before = "0.10 0.20 0.30";
  c.load_after = "1.00 0.50 0.40";
  c.cores = 2;
  c.wall_s = 100;
  c.other_cpu_s = 20;
  c.threads = {1, 2};
  c.measurement = "full";
  c.torch_version = "1.13.0";
  c.child_env = "MALLOC_TOP_PAD_=1";
  c.torch_env = "GOMP_SPINCOUNT=2000";
  c.json_dir = "bench/timing";
  return c;
}

BenchInputs Inputs() {
  BenchInputs in;
  in.gbench_json["peak"] = Doc(
      {Entry("BM_Fp32Peak/real_time/threads:1", 0, 10, "ms", "\"GFLOP/s\": 200.0, \"lanes\": 16"),
       Entry("BM_Fp32Peak/real_time/threads:2", 0, 10, "ms", "\"GFLOP/s\": 400.0, \"lanes\": 16")});
  std::vector<std::string> env;
  for (int rep = 0; rep < 3; ++rep) {
    env.push_back(Entry("BM_Env_BareMjStep/hopper/num_envs:8/real_time", rep, 100, "us",
                        "\"items_per_second\": 10000.0"));
    // medians 9,000 and 18,000 steps/s: ratios 0.90 and 1.80
    env.push_back(Entry("BM_Env_Step/hopper/num_envs:8/threads:1/real_time", rep, 100, "us",
                        "\"items_per_second\": " + std::to_string(8000 + 1000 * rep)));
    env.push_back(Entry("BM_Env_Step/hopper/num_envs:8/threads:2/real_time", rep, 100, "us",
                        "\"items_per_second\": 18000.0"));
  }
  in.gbench_json["env"] = Doc(env);
  in.files["env"] = "env.json";
  // 5 ms per update at 100 GFLOP/s (50% of the 1-thread peak); PyTorch 10 ms: 2x
  in.gbench_json["sac"] = Doc({Entry("BM_Sac_Update/threads:1/real_time", 0, 5, "ms",
                                     "\"GFLOP/s\": 100.0, \"updates/s\": 200.0")});
  in.sac_torch_lines = {
      "{\"name\": \"torch_sac_update\", \"threads\": 1, \"ms_per_update\": 10.0, \"blas\": "
      "[\"/usr/lib/x86_64-linux-gnu/openblas-openmp/libblas.so.3\", "
      "\"/usr/lib/x86_64-linux-gnu/openblas-openmp/libopenblasp-r0.3.21.so\"]}",
      "{\"name\": \"torch_sac_update\", \"threads\": 1, \"ms_per_update\": 12.0}",
      "{\"name\": \"torch_sac_update\", \"threads\": 1, \"ms_per_update\": 8.0}"};
  return in;
}

TEST(BenchTableTest, EnvRowsStandBesideTheBareLoopWithTheirRatio) {
  const std::string md = RenderBenchTable(Context(), Inputs());
  EXPECT_NE(md.find("    ./afbench bench --suites env,sac\n"), std::string::npos) << md;
  EXPECT_NE(md.find("- Machine: Test CPU (2 cores), AVX-512."), std::string::npos) << md;
  EXPECT_NE(md.find("0.10 0.20 0.30 before, 1.00 0.50 0.40 after"), std::string::npos) << md;
  EXPECT_NE(md.find("other processes used 20 CPU-s during the run (10% of the machine's 2 cores)"),
            std::string::npos)
      << md;
  // median of 8000, 9000, 10000; spread (10000 - 8000) / 9000
  EXPECT_NE(md.find("| hopper, N = 8 | 1 | 9,000 | 22% | 10,000 | **0.90×** |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("| hopper, N = 8 | 2 | 18,000 | 0% | 10,000 | **1.80×** |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("[`env.json`](bench/timing/env.json)"), std::string::npos) << md;
}

TEST(BenchTableTest, PeakAndPyTorchReferencesGiveRatioAndPercentOfPeak) {
  const std::string md = RenderBenchTable(Context(), Inputs());
  EXPECT_NE(md.find("| 1 | 200.0 | — | 200.0 | — |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 2 | 400.0 | — | 200.0 | **2.00×** |"), std::string::npos) << md;
  EXPECT_NE(md.find("AVX-512 (16 floats per FMA)"), std::string::npos) << md;
  EXPECT_NE(md.find("torch 1.13.0 from /usr/bin/python3, BLAS libopenblasp-r0.3.21.so, "
                    "`OMP_NUM_THREADS` = the row's thread count, `GOMP_SPINCOUNT=2000`"),
            std::string::npos)
      << md;
  // PyTorch median 10 ms over afbench 5 ms
  EXPECT_NE(md.find("| SAC update | 1 | 5.00 ms | — | 10.0 ms | **2.00×** | 100.0 | 50% |"),
            std::string::npos)
      << md;
}

// The AFTT training rows stand beside the PyTorch peer's steps/s (speed-up = afbench / PyTorch);
// a thread count the peer did not run says so.
TEST(BenchTableTest, AfttTrainingStandsBesideItsPyTorchPeer) {
  BenchInputs in = Inputs();
  // 2 steps/s at 130 GFLOP/s (65% of the 1-thread peak); PyTorch 0.5 steps/s: 4x
  in.gbench_json["tt"] = Doc({Entry("BM_Tt_TrainStep/threads:1/min_time:5.000/real_time", 0, 500,
                                    "ms", "\"GFLOP/s\": 130.0, \"steps_per_s\": 2.0"),
                              Entry("BM_Tt_TrainStep/threads:2/min_time:5.000/real_time", 0, 280,
                                    "ms", "\"GFLOP/s\": 232.0, \"steps_per_s\": 3.57")});
  in.tt_torch_json[1] = "{\"threads\": 1, \"train_steps_per_s\": 0.5}";
  in.files["tt"] = "tt.json";
  in.files["tt_torch_t1"] = "tt_torch_t1.json";
  const std::string md = RenderBenchTable(Context(), in);
  EXPECT_NE(md.find("| AFTT training step (batch 64, 10 transitions) | 1 | 2.00 steps/s | — | "
                    "0.500 steps/s | **4.00×** | 130.0 | 65% |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| AFTT training step (batch 64, 10 transitions) | 2 | 3.57 steps/s | — | "
                    "not run | — | 232.0 | 58% |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("[`tt_torch_t1.json`](bench/timing/tt_torch_t1.json)"), std::string::npos)
      << md;
  in.tt_torch_json[2] = "not json";
  EXPECT_THROW(RenderBenchTable(Context(), in), Error);
}

TEST(BenchTableTest, SkippedPeersAndThreadFilterAreStated) {
  BenchContext c = Context();
  c.torch_note = "--no-torch";
  c.threads = {1};
  const std::string md = RenderBenchTable(c, Inputs());
  EXPECT_NE(md.find("PyTorch peers: not run (--no-torch)"), std::string::npos) << md;
  EXPECT_NE(md.find("| SAC update | 1 | 5.00 ms | — | not run | — |"), std::string::npos) << md;
  EXPECT_EQ(md.find("| hopper, N = 8 | 2 |"), std::string::npos) << md;
}

TEST(BenchTableTest, LoadedMachineIsFlagged) {
  BenchContext c = Context();
  c.other_cpu_s = -1;  // not measured: the load average before the run decides
  EXPECT_EQ(RenderBenchTable(c, Inputs()).find("not idle"), std::string::npos);
  c.load_before = "1.60 1.65 2.05";
  EXPECT_NE(RenderBenchTable(c, Inputs()).find("**The machine was not idle**"), std::string::npos);
  // measured: other processes' CPU time during the run decides, whatever the load average
  c.wall_s = 100;
  c.cores = 2;
  c.other_cpu_s = 1;  // a high load average left by work that stopped before the run
  EXPECT_EQ(RenderBenchTable(c, Inputs()).find("not idle"), std::string::npos);
  c.load_before = "0.10 0.10 0.10";
  c.other_cpu_s = 40;  // 20% of the cores
  EXPECT_NE(RenderBenchTable(c, Inputs()).find("**The machine was not idle**"), std::string::npos);
}

TEST(BenchTableTest, NonFiniteCountersOfGoogleBenchmarkAreRead) {
  BenchInputs in = Inputs();
  // GB's aggregates of an all-zero counter: "cv": NaN, not JSON
  const std::string agg =
      "{\"name\": \"BM_Env_Step/hopper/num_envs:8/threads:1/real_time_cv\", \"run_name\": "
      "\"BM_Env_Step/hopper/num_envs:8/threads:1/real_time\", \"run_type\": \"aggregate\", "
      "\"aggregate_name\": \"cv\", \"real_time\": 0.1, \"diverged\": NaN, \"x\": -inf}";
  in.gbench_json["env"].insert(in.gbench_json["env"].size() - 2, ", " + agg);
  const std::string md = RenderBenchTable(Context(), in);
  EXPECT_NE(md.find("| hopper, N = 8 | 1 | 9,000 | 22% | 10,000 | **0.90×** |"), std::string::npos)
      << md;
}

TEST(BenchTableTest, BadJsonNamesTheSuite) {
  BenchInputs in = Inputs();
  in.gbench_json["env"] = "{not json";
  try {
    RenderBenchTable(Context(), in);
    FAIL() << "expected afb::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("suite 'env'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace afb::reports
