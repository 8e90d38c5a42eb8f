// The timing table (reports/timing-benchmarks.md): Google Benchmark JSON of the suite's bench
// binaries, each benchmark beside the reference measured in the same run (fp32 peak of a
// register-only FMA loop, the bare mj_step loop, the PyTorch peer scripts), rendered as Markdown
// with the machine, the load, the thread counts and the command. `afbench bench` runs the
// binaries and calls RenderBenchTable (suite/cli/cmd_bench.cc).
#pragma once

#include <map>
#include <string>
#include <vector>

namespace afb::reports {

// The suites `afbench bench --suites` knows, in the order the table shows them, and the bench
// binary each one runs. "peak" (the fp32 FMA loop in nn_bench) is measured in every run.
struct BenchSuite {
  const char* name;
  const char* binary;
  const char* what;
};
const std::vector<BenchSuite>& BenchSuites();

// Everything one run measured. Keys of gbench_json: "peak", "env", "nn", "sac", "planner", "tt"
// (a suite that did not run is absent); values are the text of the --benchmark_out JSON files.
struct BenchInputs {
  std::map<std::string, std::string> gbench_json;
  std::vector<std::string> sac_torch_lines;       // sac_update_torch.py's JSON lines
  std::map<int, std::string> planner_torch_json;  // afdt_torch.py --json, per thread count
  std::map<int, std::string> tt_torch_json;       // aftt_torch.py --json, per thread count
  std::map<std::string, std::string> files;       // suite or "sac_torch"/"planner_torch_t<T>"/
                                                  // "tt_torch_t<T>" -> file name inside json_dir
                                                  // (for links)
};

// Where and how the numbers were made, printed above the tables.
struct BenchContext {
  std::string command;   // exactly as typed, e.g. "./afbench bench"
  std::string date_utc;  // "2026-12-14 10:00 UTC"
  std::string commit;
  std::string machine;                  // CPU model, cores, vector ISA
  std::string load_before, load_after;  // /proc/loadavg's three averages
  double other_cpu_s = -1;  // CPU seconds other processes used during the run (< 0: unknown)
  double wall_s = 0;        // length of the run
  int cores = 0;
  std::vector<int> threads;
  std::string measurement;  // repetitions and minimum times
  std::string torch_note;   // empty when the PyTorch peers ran, else why they did not
  std::string torch_version;
  std::string child_env;  // environment every benchmark process ran with
  std::string torch_env;  // and the PyTorch peers in addition (besides OMP_NUM_THREADS)
  std::string json_dir;   // raw files, relative to the Markdown file
};

// The Markdown text. Throws afb::Error naming the input that is not valid JSON.
std::string RenderBenchTable(const BenchContext& context, const BenchInputs& inputs);

}  // namespace afb::reports
