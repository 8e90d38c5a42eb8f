// afbench bench: runs the Google Benchmark binaries (next to this binary, in bench/) and their
// references in one go (the fp32 FMA-loop peak, the bare mj_step loop inside env_bench, the
// PyTorch peer scripts through /usr/bin/python3), keeps the raw JSON and renders the timing
// table (reports/bench_table.h) into one Markdown file, written atomically.
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/provenance.h"
#include "reports/bench_table.h"
#include "suite/cli/commands.h"

namespace afb::cli {
namespace {

namespace fs = std::filesystem;

// The files an `afbench bench` run wrote into its --json-dir: run.json and the ones it lists.
std::set<std::string> BenchOutputFiles(const std::string& dir) {
  std::set<std::string> own = {"run.json"};
  const nlohmann::json j =
      nlohmann::json::parse(ReadFile(dir + "/run.json"), nullptr, /*allow_exceptions=*/false);
  if (j.is_object() && j.contains("files") && (j["files"].is_object() || j["files"].is_array()))
    for (const auto& f : j["files"])
      if (f.is_string()) own.insert(fs::path(f.get<std::string>()).filename().string());
  return own;
}

// True when `dir` holds the run.json of an `afbench bench` run.
bool IsBenchOutput(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_regular_file(dir + "/run.json", ec)) return false;
  const nlohmann::json j =
      nlohmann::json::parse(ReadFile(dir + "/run.json"), nullptr, /*allow_exceptions=*/false);
  return j.is_object() && j.contains("gbench_commands");
}

namespace fs = std::filesystem;

constexpr const char* kPython = "/usr/bin/python3";
// The malloc settings afb::ConfigureMalloc() sets, as environment for every child (the PyTorch
// peers too, so the comparison is fair: platform.md, measured performance traps).
// The PyTorch peers' OpenMP (libgomp) waits like afbench's nn::TaskTeam: spin briefly (2,000
// pauses), then sleep. With libgomp's default spin-wait a 2-thread SAC update took 1.2 s instead
// of 20 ms on a loaded machine; on a quiet one the workers never get to sleeping anyway.
const std::pair<std::string, std::string> kTorchSpin = {"GOMP_SPINCOUNT", "2000"};
const std::vector<std::pair<std::string, std::string>> kChildEnv = {
    {"MALLOC_MMAP_THRESHOLD_", "33554432"},
    {"MALLOC_TRIM_THRESHOLD_", "17179869184"},
    {"MALLOC_TOP_PAD_", "268435456"}};

struct BenchArgs {
  std::string suites = "all", threads = "1,2", out = "reports/timing-benchmarks.md", json_dir;
  bool quick = false, no_torch = false;
};

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

// The command line as typed, with the launcher's name ("./afbench") in front.
std::string CommandLine() {
  std::ifstream f("/proc/self/cmdline", std::ios::binary);
  std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::vector<std::string> argv;
  size_t start = 0;
  while (start < all.size()) {
    size_t end = all.find('\0', start);
    if (end == std::string::npos) end = all.size();
    argv.push_back(all.substr(start, end - start));
    start = end + 1;
  }
  std::string cmd = "./afbench";
  for (size_t i = 1; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    const bool plain = !a.empty() && a.find_first_not_of(
                                         "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLM"
                                         "NOPQRSTUVWXYZ0123456789_./,=:+-") == std::string::npos;
    cmd += " " + (plain ? a : "'" + a + "'");
  }
  return cmd;
}

std::string LoadAverage() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return a.empty() ? "unknown" : a + " " + b + " " + c;
}

// Busy CPU seconds of the whole machine so far (/proc/stat), < 0 if unreadable.
double MachineBusySeconds() {
  std::ifstream f("/proc/stat");
  std::string cpu;
  long long user = 0, nice = 0, system = 0, idle = 0, iowait = 0, irq = 0, softirq = 0, steal = 0;
  if (!(f >> cpu >> user >> nice >> system >> idle >> iowait >> irq >> softirq >> steal) ||
      cpu != "cpu")
    return -1;
  return double(user + nice + system + irq + softirq + steal) / double(sysconf(_SC_CLK_TCK));
}

// CPU seconds this process and its finished children used.
double OwnCpuSeconds() {
  double s = 0;
  for (int who : {RUSAGE_SELF, RUSAGE_CHILDREN}) {
    rusage u{};
    getrusage(who, &u);
    s += double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  }
  return s;
}

std::string CpuFlagsIsa() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("flags", 0) == 0) {
      auto has = [&](const char* flag) {
        return line.find(std::string(" ") + flag + " ") != std::string::npos ||
               line.ends_with(std::string(" ") + flag);
      };
      if (has("avx512f")) return "AVX-512";
      if (has("avx2")) return "AVX2";
      return "no AVX2";
    }
  return "ISA unknown";
}

// The PyTorch peers' environment at t threads: OpenMP threads and waits (kTorchSpin), and
// OpenBLAS left to detect the CPU itself. An empty value unsets a variable: a machine-wide
// OPENBLAS_CORETYPE (this project's VM sets Haswell) would hold PyTorch to lesser kernels than
// the CPU has (2026-12-17, AMD EPYC with AVX-512, 1 thread: SAC update 13.6 ms on the Haswell
// kernels, 7.05 ms on the Cooperlake ones OpenBLAS detects; AFDT training step 5.7 against
// 9.7 steps/s; reports/timing-benchmarks.md).
std::vector<std::pair<std::string, std::string>> TorchEnv(int t) {
  return {{"OMP_NUM_THREADS", std::to_string(t)}, kTorchSpin, {"OPENBLAS_CORETYPE", ""}};
}

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof(buf), "%Y-%m-%d %H:%M UTC", &tm);
  return buf;
}

// Runs argv with extra environment, stdout into stdout_path (appended) and stderr into
// log_path (appended); returns the exit code (128 + signal when killed).
int RunChild(const std::vector<std::string>& argv,
             const std::vector<std::pair<std::string, std::string>>& env,
             const std::string& stdout_path, const std::string& log_path) {
  std::fflush(stdout);
  std::fflush(stderr);
  const pid_t pid = fork();
  if (pid < 0) Fail("fork failed: {}", std::strerror(errno));
  if (pid == 0) {
    const int out = open(stdout_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    const int log = open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (out < 0 || log < 0) _exit(126);
    dup2(out, 1);
    dup2(log, 2);
    for (const auto& [k, v] : env) {
      if (v.empty())
        unsetenv(k.c_str());
      else
        setenv(k.c_str(), v.c_str(), 1);
    }
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

std::string LastLine(const std::string& path) {
  std::ifstream f(path);
  std::string line, last;
  while (std::getline(f, line))
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  return last;
}

std::string ThreadRegex(const std::vector<int>& threads) {
  std::string r = "threads:(";
  for (size_t i = 0; i < threads.size(); ++i) r += (i ? "|" : "") + std::to_string(threads[i]);
  return r + ")(/|$)";
}

// Google Benchmark --benchmark_filter of each suite (and of the peak), for the chosen threads.
std::string SuiteFilter(const std::string& suite, const std::vector<int>& threads) {
  const std::string t = ThreadRegex(threads);
  if (suite == "peak") return "^BM_Fp32Peak/.*" + t;
  if (suite == "env") return "^BM_Env_(BareMjStep/|Step/.*" + t + ")";
  if (suite == "nn") return "^BM_Linear_";
  if (suite == "sac") return "^BM_Sac_.*" + t;
  if (suite == "planner") return "^BM_Planner_.*" + t;
  if (suite == "tt") return "^BM_(Tt|Afdt)_.*" + t;
  Fail("no filter for suite '{}'", suite);
}

class BenchRun {
 public:
  explicit BenchRun(const BenchArgs& a) : a_(a) {}

  void Run() {
    const auto t0 = std::chrono::steady_clock::now();
    ParseArgs();
    LocateBinaries();
    const double busy0 = MachineBusySeconds(), own0 = OwnCpuSeconds();
    ctx_.load_before = LoadAverage();
    ctx_.date_utc = UtcNow();
    ctx_.command = CommandLine();
    ctx_.commit = SourceCommit();
    ctx_.cores = int(sysconf(_SC_NPROCESSORS_ONLN));
    ctx_.machine = MachineDescription() + ", " + CpuFlagsIsa();
    ctx_.threads = threads_;
    ctx_.measurement = a_.quick
                           ? fmt::format(
                                 "quick (--quick: {} repetition, --benchmark_min_time={}; "
                                 "PyTorch peers shortened), for tests, not for quoting",
                                 reps_, min_time_)
                           : fmt::format(
                                 "full: {} repetitions of every benchmark, "
                                 "--benchmark_min_time={} s (training steps: their own 3–5 s); "
                                 "the SAC peer {} runs of 300 updates, the AFDT peer 3 s per "
                                 "measurement, the AFTT peer 10 s of training steps",
                                 reps_, min_time_, reps_);
    for (const auto& [k, v] : kChildEnv)
      ctx_.child_env += (ctx_.child_env.empty() ? "" : " ") + k + "=" + v;
    for (const auto& [k, v] : TorchEnv(1))
      if (k != "OMP_NUM_THREADS")
        ctx_.torch_env +=
            (ctx_.torch_env.empty() ? "" : " ") + (v.empty() ? "unset " + k : k + "=" + v);
    CheckTorch();

    MakeDirs(fs::path(json_dir_).parent_path().string().empty()
                 ? "."
                 : fs::path(json_dir_).parent_path().string());
    // --json-dir replaces only afbench's own bench output: a folder without its run.json is
    // refused before anything is measured or written
    {
      std::error_code ec;
      if (fs::exists(json_dir_, ec) &&
          (!fs::is_directory(json_dir_, ec) ||
           (!fs::is_empty(json_dir_, ec) && !IsBenchOutput(json_dir_))))
        Fail(
            "{} is not a folder of afbench bench output (it has no run.json of afbench's); "
            "--json-dir replaces only that (--json-dir)",
            json_dir_);
    }
    stage_ = json_dir_ + ".tmp." + std::to_string(getpid());
    fs::remove_all(stage_);
    MakeDirs(stage_);
    fmt::print("afbench bench: suites {}, threads {}, {} measurement; load average {}\n",
               fmt::join(suites_, ","), a_.threads, a_.quick ? "quick" : "full", ctx_.load_before);

    RunGbench("peak");
    for (const std::string& s : suites_) {
      RunGbench(s);
      if (s == "sac" && ctx_.torch_note.empty()) RunSacTorch();
      if (s == "planner" && ctx_.torch_note.empty())
        RunPeerPerThread("planner", "afdt_torch.py", a_.quick ? "0.6" : "3", "planner_torch",
                         &in_.planner_torch_json);
      if (s == "tt" && ctx_.torch_note.empty())
        RunPeerPerThread("tt", "aftt_torch.py", a_.quick ? "0.5" : "10", "tt_torch",
                         &in_.tt_torch_json);
    }

    ctx_.load_after = LoadAverage();
    ctx_.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double busy1 = MachineBusySeconds(), own1 = OwnCpuSeconds();
    if (busy0 >= 0 && busy1 >= 0) ctx_.other_cpu_s = std::max(0.0, (busy1 - busy0) - (own1 - own0));

    // Links from the Markdown file to the raw files.
    const fs::path out_dir = fs::absolute(fs::path(a_.out)).parent_path();
    ctx_.json_dir = fs::relative(fs::absolute(json_dir_), out_dir).string();
    const std::string md = reports::RenderBenchTable(ctx_, in_);
    WriteMeta();
    Publish();
    WriteFileAtomic(a_.out, md);
    fmt::print("timing table written to {} (raw data in {}/) in {:.0f} s; load average {}\n",
               a_.out, json_dir_, ctx_.wall_s, ctx_.load_after);
  }

 private:
  void ParseArgs() {
    std::vector<std::string> known;
    for (const reports::BenchSuite& s : reports::BenchSuites()) known.push_back(s.name);
    const std::vector<std::string> asked = SplitList(a_.suites);
    if (asked.empty()) Fail("--suites is empty (known: {}, all)", fmt::join(known, ", "));
    std::vector<std::string> chosen;
    for (const std::string& s : asked) {
      if (s == "all") {
        chosen = known;
        continue;
      }
      if (std::find(known.begin(), known.end(), s) == known.end())
        Fail("unknown suite '{}' (known: {}, all)", s, fmt::join(known, ", "));
      chosen.push_back(s);
    }
    for (const std::string& k : known)  // table order, no duplicates
      if (std::find(chosen.begin(), chosen.end(), k) != chosen.end()) suites_.push_back(k);
    for (const std::string& t : SplitList(a_.threads)) {
      if (t != "1" && t != "2")
        Fail(
            "--threads {}: the benchmarks are registered for 1 and 2 threads only (e.g. "
            "--threads 1,2)",
            t);
      if (std::find(threads_.begin(), threads_.end(), std::stoi(t)) == threads_.end())
        threads_.push_back(std::stoi(t));
    }
    if (threads_.empty()) Fail("--threads is empty (e.g. --threads 1,2)");
    std::sort(threads_.begin(), threads_.end());
    if (a_.out.empty()) Fail("--out is empty");
    json_dir_ = a_.json_dir;
    if (json_dir_.empty()) {
      const fs::path parent = fs::path(a_.out).parent_path();
      json_dir_ = (parent / "bench" / "timing").string();
    }
    while (json_dir_.size() > 1 && json_dir_.back() == '/') json_dir_.pop_back();
    reps_ = a_.quick ? 1 : 3;
    min_time_ = a_.quick ? "0.05" : "0.5";
  }

  void LocateBinaries() {
    std::error_code ec;
    const fs::path self = fs::read_symlink("/proc/self/exe", ec);
    if (ec) Fail("cannot read /proc/self/exe: {}", ec.message());
    bench_dir_ = (self.parent_path() / "bench").string();
    std::vector<std::string> needed = {"nn_bench"};  // the fp32 peak
    for (const std::string& s : suites_)
      for (const reports::BenchSuite& b : reports::BenchSuites())
        if (s == b.name) needed.push_back(b.binary);
    for (const std::string& name : needed) {
      const std::string path = bench_dir_ + "/" + name;
      if (access(path.c_str(), X_OK) != 0)
        Fail(
            "missing benchmark binary {}: build it with `cmake --build --preset release "
            "--target benches` (./afbench bench builds it)",
            path);
      binaries_[name] = path;
    }
  }

  void CheckTorch() {
    if (a_.no_torch) {
      ctx_.torch_note = "--no-torch";
      return;
    }
    const bool wants = std::find(suites_.begin(), suites_.end(), "sac") != suites_.end() ||
                       std::find(suites_.begin(), suites_.end(), "planner") != suites_.end() ||
                       std::find(suites_.begin(), suites_.end(), "tt") != suites_.end();
    if (!wants) {
      ctx_.torch_note = "no suite with a PyTorch peer was run";
      return;
    }
    for (const char* script : {"sac_update_torch.py", "afdt_torch.py", "aftt_torch.py"})
      if (!fs::exists(Script(script))) {
        ctx_.torch_note = fmt::format("{} not found", Script(script));
        return;
      }
    if (access(kPython, X_OK) != 0) {
      ctx_.torch_note = fmt::format("{} not found", kPython);
      return;
    }
    const std::string tmp = fmt::format("/tmp/afbench-torch-check.{}", getpid());
    const int code =
        RunChild({kPython, "-c", "import torch; print(torch.__version__)"}, {}, tmp, "/dev/null");
    ctx_.torch_version = LastLine(tmp);
    fs::remove(tmp);
    if (code != 0 || ctx_.torch_version.empty()) {
      ctx_.torch_note = fmt::format(
          "{} cannot import torch: install Debian's python3-torch and libopenblas0-openmp",
          kPython);
      ctx_.torch_version.clear();
      fmt::print("PyTorch peers skipped: {}\n", ctx_.torch_note);
    }
  }

  std::string Script(const std::string& name) const {
    return std::string(AFB_SOURCE_DIR) + "/suite/bench/" + name;
  }

  // Runs one step; on failure names it, its exit code, the log's last line and the log.
  void Step(const std::string& label, const std::vector<std::string>& argv,
            const std::vector<std::pair<std::string, std::string>>& extra_env,
            const std::string& stdout_path, const std::string& log_path) {
    fmt::print("  {} ... ", label);
    std::fflush(stdout);
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::pair<std::string, std::string>> env = kChildEnv;
    env.insert(env.end(), extra_env.begin(), extra_env.end());
    const int code = RunChild(argv, env, stdout_path, log_path);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (code != 0) {
      fmt::print("failed\n");
      Fail("{} failed (exit code {}): {} (log: {}, kept with the partial results in {})", label,
           code, LastLine(log_path), log_path, stage_);
    }
    fmt::print("{:.0f} s\n", s);
  }

  void RunGbench(const std::string& suite) {
    std::string binary = "nn_bench";
    for (const reports::BenchSuite& b : reports::BenchSuites())
      if (suite == b.name) binary = b.binary;
    const std::string json = suite + ".json", log = stage_ + "/" + suite + ".log";
    const std::string filter = SuiteFilter(suite, threads_);
    Step(fmt::format("{}: {} --benchmark_filter='{}'", suite, binary, filter),
         {binaries_.at(binary), "--benchmark_out=" + stage_ + "/" + json,
          "--benchmark_out_format=json", "--benchmark_filter=" + filter,
          fmt::format("--benchmark_repetitions={}", reps_), "--benchmark_min_time=" + min_time_},
         {}, log, log);
    in_.gbench_json[suite] = ReadFile(stage_ + "/" + json);
    in_.files[suite] = json;
    gbench_args_[suite] = fmt::format(
        "{} --benchmark_filter='{}' --benchmark_repetitions={} --benchmark_min_time={} "
        "--benchmark_out={} --benchmark_out_format=json",
        binary, filter, reps_, min_time_, json);
  }

  void RunSacTorch() {
    const std::string log = stage_ + "/sac_torch.log";
    std::string jsonl;
    for (int rep = 0; rep < reps_; ++rep)
      for (int t : threads_)
        for (bool guided : {false, true}) {
          std::vector<std::string> argv = {kPython, Script("sac_update_torch.py"), "--threads",
                                           std::to_string(t)};
          if (guided) argv.push_back("--guided");
          if (a_.quick)
            for (const char* x : {"--updates", "30", "--warmup", "5"}) argv.push_back(x);
          const std::string out = stage_ + "/sac_torch.out";
          fs::remove(out);
          Step(fmt::format("sac: PyTorch peer, {} thread{}{} (run {}/{})", t, t > 1 ? "s" : "",
                           guided ? ", guided" : "", rep + 1, reps_),
               argv, TorchEnv(t), out, log);
          const std::string line = LastLine(out);
          fs::remove(out);
          if (line.empty()) Fail("sac_update_torch.py printed nothing (log: {})", log);
          in_.sac_torch_lines.push_back(line);
          jsonl += line + "\n";
        }
    WriteFileAtomic(stage_ + "/sac_update_torch.jsonl", jsonl);
    in_.files["sac_torch"] = "sac_update_torch.jsonl";
  }

  // A peer script that times one thread count per call (afdt_torch.py, aftt_torch.py): its
  // --json for each of the run's thread counts, as <prefix>_t<T>.json, into `out`.
  void RunPeerPerThread(const std::string& suite, const std::string& script,
                        const std::string& seconds, const std::string& prefix,
                        std::map<int, std::string>* out) {
    const std::string log = stage_ + "/" + prefix + ".log";
    for (int t : threads_) {
      const std::string json = fmt::format("{}_t{}.json", prefix, t);
      Step(fmt::format("{}: PyTorch peer, {} thread{}", suite, t, t > 1 ? "s" : ""),
           {kPython, Script(script), "--threads", std::to_string(t), "--seconds", seconds, "--json",
            stage_ + "/" + json},
           TorchEnv(t), log, log);
      (*out)[t] = ReadFile(stage_ + "/" + json);
      in_.files[fmt::format("{}_t{}", prefix, t)] = json;
    }
  }

  // run.json: the context of the run, beside the raw files.
  void WriteMeta() {
    nlohmann::json j;
    j["command"] = ctx_.command;
    j["date_utc"] = ctx_.date_utc;
    j["commit"] = ctx_.commit;
    j["machine"] = ctx_.machine;
    j["cores"] = ctx_.cores;
    j["load_before"] = ctx_.load_before;
    j["load_after"] = ctx_.load_after;
    j["other_cpu_s"] = ctx_.other_cpu_s;
    j["wall_s"] = ctx_.wall_s;
    j["threads"] = threads_;
    j["suites"] = suites_;
    j["quick"] = a_.quick;
    j["torch"] = ctx_.torch_note.empty() ? ctx_.torch_version : "not run: " + ctx_.torch_note;
    j["child_env"] = ctx_.child_env;
    j["torch_env"] = ctx_.torch_env + " OMP_NUM_THREADS=<threads>";
    j["gbench_commands"] = gbench_args_;
    j["files"] = in_.files;
    WriteFileAtomic(stage_ + "/run.json", j.dump(1) + "\n");
  }

  // Replaces json_dir with the staging folder (the previous raw files go only once the new
  // ones are complete).
  void Publish() {
    // The children's console logs only matter when a step fails (then the folder is kept).
    for (const auto& e : fs::directory_iterator(stage_))
      if (e.path().extension() == ".log") fs::remove(e.path());
    const std::string old = json_dir_ + ".old." + std::to_string(getpid());
    if (fs::exists(json_dir_)) fs::rename(json_dir_, old);
    fs::rename(stage_, json_dir_);
    if (fs::exists(old)) {
      // what the previous run wrote goes; anything else in the folder is kept
      const std::set<std::string> own = BenchOutputFiles(old);
      for (const auto& e : fs::directory_iterator(old)) {
        const std::string name = e.path().filename().string();
        if (!own.count(name) && !fs::exists(fs::path(json_dir_) / name))
          fs::rename(e.path(), fs::path(json_dir_) / name);
      }
      fs::remove_all(old);
    }
  }

  const BenchArgs& a_;
  std::vector<std::string> suites_;
  std::vector<int> threads_;
  std::string json_dir_, stage_, bench_dir_, min_time_;
  int reps_ = 3;
  std::map<std::string, std::string> binaries_, gbench_args_;
  reports::BenchContext ctx_;
  reports::BenchInputs in_;
};

}  // namespace

void AddBenchCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "bench",
      "Timing table: the Google Benchmark suites beside their references (fp32 peak, bare "
      "mj_step loop, PyTorch peers), measured in one run");
  auto a = std::make_shared<BenchArgs>();
  cmd->add_option("--suites", a->suites, "Comma list of env, nn, sac, planner, tt, or all")
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "Thread counts to measure (1, 2 or 1,2)")
      ->capture_default_str();
  cmd->add_flag("--quick", a->quick,
                "Short measurement (1 repetition, short minimum times): about a minute, for tests");
  cmd->add_option("--out", a->out, "Markdown file to write")->capture_default_str();
  cmd->add_option("--json-dir", a->json_dir,
                  "Folder for the raw JSON (default: bench/timing beside --out)");
  cmd->add_flag("--no-torch", a->no_torch, "Skip the PyTorch peers");
  cmd->callback([a] { BenchRun(*a).Run(); });
}

}  // namespace afb::cli
