#include "reports/bench_table.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <set>

#include "core/error.h"

namespace afb::reports {

const std::vector<BenchSuite>& BenchSuites() {
  static const std::vector<BenchSuite> suites = {
      {"env", "env_bench", "BatchedEnv::Step vs the bare mj_step loop"},
      {"nn", "nn_bench", "Linear layer GEMMs vs the fp32 peak"},
      {"sac", "nn_bench", "SAC update vs its PyTorch peer"},
      {"planner", "planner_bench", "AFDT training step and planning vs PyTorch"},
      {"tt", "tt_bench", "AFTT (AF-Guide[TT]) training and beam search beside AFDT"},
  };
  return suites;
}

namespace {

using nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Median, min and max of one metric over the repetitions of a benchmark.
struct Stat {
  std::vector<double> values;
  bool ok() const { return !values.empty(); }
  double median() const {
    if (values.empty()) return kNaN;
    std::vector<double> v = values;
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  }
  // (max - min) / median, or NaN with fewer than 2 repetitions.
  double spread() const {
    if (values.size() < 2) return kNaN;
    const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
    return (*hi - *lo) / median();
  }
};

// One benchmark instance (its run_name), its repetitions folded.
struct Case {
  std::string family;               // "BM_Env_Step"
  std::vector<std::string> pos;     // name parts without ':' ("halfcheetah")
  std::map<std::string, int> args;  // "num_envs" -> 8, "threads" -> 2 (numeric parts only)
  Stat real_s;                      // wall seconds per iteration
  Stat cpu_s;                       // CPU seconds per iteration (GB's threads summed)
  std::map<std::string, Stat> counters;

  int arg(const std::string& k, int fallback = -1) const {
    auto it = args.find(k);
    return it == args.end() ? fallback : it->second;
  }
  int threads() const { return arg("threads", 1); }
  double counter(const std::string& k) const {
    auto it = counters.find(k);
    return it == counters.end() ? kNaN : it->second.median();
  }
  const Stat* stat(const std::string& k) const {
    auto it = counters.find(k);
    return it == counters.end() ? nullptr : &it->second;
  }
};

// Google Benchmark writes non-finite counters as bare NaN / inf (e.g. the cv of a counter that
// is 0 in every repetition), which is not JSON: read them as null.
std::string NonFiniteToNull(const std::string& text) {
  static const std::regex kNonFinite(R"((:\s*)-?(NaN|nan|inf|Infinity)(\s*[,}\]]))");
  return std::regex_replace(text, kNonFinite, "$1null$3");
}

json ParseJson(const std::string& text, const std::string& what) {
  json j = json::parse(NonFiniteToNull(text), nullptr, false);
  if (j.is_discarded()) Fail("{}: not valid JSON", what);
  return j;
}

double UnitSeconds(const std::string& unit) {
  if (unit == "ns") return 1e-9;
  if (unit == "us") return 1e-6;
  if (unit == "ms") return 1e-3;
  return 1.0;
}

// Cases of one Google Benchmark JSON file in the order they ran. Aggregates are ignored (the
// repetitions are folded here, so medians and spreads do not depend on GB's flags).
std::vector<Case> ParseGbench(const std::string& text, const std::string& what) {
  const json j = ParseJson(text, what);
  if (!j.contains("benchmarks") || !j["benchmarks"].is_array())
    Fail("{}: no \"benchmarks\" array (not Google Benchmark JSON)", what);
  static const std::set<std::string> kNotCounters = {"family_index", "per_family_instance_index",
                                                     "repetitions",  "repetition_index",
                                                     "threads",      "iterations",
                                                     "real_time",    "cpu_time"};
  std::vector<Case> cases;
  std::map<std::string, size_t> index;
  for (const json& b : j["benchmarks"]) {
    if (b.value("run_type", "iteration") != "iteration") continue;
    if (b.value("error_occurred", false)) continue;
    const std::string run_name = b.value("run_name", b.value("name", ""));
    auto [it, fresh] = index.emplace(run_name, cases.size());
    if (fresh) {
      Case c;
      size_t start = 0;
      bool first = true;
      while (start <= run_name.size()) {
        size_t slash = run_name.find('/', start);
        if (slash == std::string::npos) slash = run_name.size();
        const std::string part = run_name.substr(start, slash - start);
        start = slash + 1;
        if (first) {
          c.family = part;
          first = false;
          continue;
        }
        const size_t colon = part.find(':');
        if (colon == std::string::npos) {
          if (part != "real_time" && part != "manual_time" && part != "process_time")
            c.pos.push_back(part);
        } else {
          try {
            c.args[part.substr(0, colon)] = std::stoi(part.substr(colon + 1));
          } catch (const std::exception&) {
            c.pos.push_back(part);
          }
        }
      }
      cases.push_back(std::move(c));
    }
    Case& c = cases[it->second];
    if (b.contains("real_time") && b["real_time"].is_number())
      c.real_s.values.push_back(b["real_time"].get<double>() *
                                UnitSeconds(b.value("time_unit", "ns")));
    if (b.contains("cpu_time") && b["cpu_time"].is_number())
      c.cpu_s.values.push_back(b["cpu_time"].get<double>() *
                               UnitSeconds(b.value("time_unit", "ns")));
    for (const auto& [k, v] : b.items())
      if (v.is_number() && !kNotCounters.count(k)) c.counters[k].values.push_back(v.get<double>());
  }
  return cases;
}

// --- formatting ---

// 1234567 -> "1,234,567" without depending on the process locale.
std::string Grouped(double v) {
  if (!std::isfinite(v)) return "—";
  const long long n = std::llround(v);
  std::string digits = std::to_string(n < 0 ? -n : n), out;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return (n < 0 ? "-" : "") + out;
}

// Three significant digits, fixed notation.
std::string Sig3(double v) {
  if (!std::isfinite(v)) return "—";
  const double a = std::fabs(v);
  if (a >= 100) return Grouped(v);
  if (a >= 10) return fmt::format("{:.1f}", v);
  if (a >= 1) return fmt::format("{:.2f}", v);
  return fmt::format("{:.3f}", v);
}

std::string Seconds(double s) {
  if (!std::isfinite(s)) return "—";
  if (s >= 1) return Sig3(s) + " s";
  if (s >= 1e-3) return Sig3(s * 1e3) + " ms";
  if (s >= 1e-6) return Sig3(s * 1e6) + " µs";
  return Sig3(s * 1e9) + " ns";
}

std::string Spread(const Stat* s) {
  if (s == nullptr || !std::isfinite(s->spread())) return "—";
  return fmt::format("{:.0f}%", 100 * s->spread());
}

std::string Ratio(double r) {
  if (!std::isfinite(r) || r <= 0) return "—";
  return r >= 100 ? fmt::format("**{:.0f}×**", r) : fmt::format("**{:.2f}×**", r);
}

std::string Gflops(double g) { return std::isfinite(g) ? fmt::format("{:.1f}", g) : "—"; }

struct Row {
  std::string label;
  int threads = 1;
  std::string value, spread, reference, ratio, gflops = "—", pct = "—";
};

class Renderer {
 public:
  Renderer(const BenchContext& c, const BenchInputs& in) : c_(c), in_(in) {
    for (const auto& [suite, text] : in.gbench_json)
      suites_[suite] = ParseGbench(text, "benchmark JSON of suite '" + suite + "'");
    for (const Case& p : Suite("peak"))
      if (p.family == "BM_Fp32Peak") {
        peak_[p.threads()] = p.counter("GFLOP/s");
        peak_case_[p.threads()] = &p;
      }
    for (size_t i = 0; i < in.sac_torch_lines.size(); ++i) {
      const json j = ParseJson(in.sac_torch_lines[i], "PyTorch SAC peer output line");
      sac_torch_[{j.value("name", ""), j.value("threads", 0)}].values.push_back(
          j.value("ms_per_update", kNaN) * 1e-3);
      if (blas_.empty() && j.contains("blas") && j["blas"].is_array())
        for (const json& lib : j["blas"])
          if (lib.is_string()) {  // the library file names the process mapped
            const std::string path = lib.get<std::string>();
            const std::string name = path.substr(path.find_last_of('/') + 1);
            if (name.find("openblas") != std::string::npos || blas_.empty()) blas_ = name;
          }
    }
    for (const auto& [t, text] : in.planner_torch_json)
      planner_torch_[t] = ParseJson(text, fmt::format("PyTorch AFDT peer JSON ({} threads)", t));
    for (const auto& [t, text] : in.tt_torch_json)
      tt_torch_[t] = ParseJson(text, fmt::format("PyTorch AFTT peer JSON ({} threads)", t));
  }

  std::string Render() {
    Header();
    Peak();
    Env();
    Nn();
    Sac();
    Planner();
    Tt();
    return out_;
  }

 private:
  const std::vector<Case>& Suite(const std::string& name) const {
    static const std::vector<Case> none;
    auto it = suites_.find(name);
    return it == suites_.end() ? none : it->second;
  }
  bool Ran(const std::string& name) const { return suites_.count(name) > 0; }
  bool Wanted(int threads) const {
    return std::find(c_.threads.begin(), c_.threads.end(), threads) != c_.threads.end();
  }
  std::string Pct(double gflops, int threads) const {
    auto it = peak_.find(threads);
    if (it == peak_.end() || !std::isfinite(gflops) || !std::isfinite(it->second)) return "—";
    return fmt::format("{:.0f}%", 100 * gflops / it->second);
  }
  std::string RawLink(const std::string& key) const {
    auto it = in_.files.find(key);
    if (it == in_.files.end()) return "";
    return fmt::format("[`{0}`]({1}/{0})", it->second, c_.json_dir);
  }
  // The GEMM kernel a benchmark ran on (nn_bench's onednn argument; -1: not recorded).
  static std::string KernelSuffix(int onednn) {
    return onednn == 1 ? ", oneDNN kernel" : onednn == 0 ? ", Eigen kernel" : "";
  }

  const Case* Find(const std::string& suite, const std::string& family,
                   const std::map<std::string, int>& args, const std::string& pos0 = "") const {
    for (const Case& c : Suite(suite)) {
      if (c.family != family) continue;
      if (!pos0.empty() && (c.pos.empty() || c.pos[0] != pos0)) continue;
      bool match = true;
      for (const auto& [k, v] : args) match = match && c.arg(k) == v;
      if (match) return &c;
    }
    return nullptr;
  }

  void Line(const std::string& s = "") { out_ += s + "\n"; }

  // Markdown table; the GFLOP/s and % of peak columns only when some row has a FLOP count.
  void Table(std::vector<std::string> head, const std::vector<Row>& rows) {
    const bool flops = std::any_of(rows.begin(), rows.end(),
                                   [](const Row& r) { return r.gflops != "—" || r.pct != "—"; });
    if (!flops) head.resize(6);
    std::string h = "|", sep = "|";
    for (size_t i = 0; i < head.size(); ++i) {
      h += " " + head[i] + " |";
      sep += i < 2 ? "---|" : "---:|";
    }
    Line(h);
    Line(sep);
    for (const Row& r : rows) {
      std::string line = fmt::format("| {} | {} | {} | {} | {} | {} |", r.label, r.threads, r.value,
                                     r.spread, r.reference, r.ratio);
      if (flops) line += fmt::format(" {} | {} |", r.gflops, r.pct);
      Line(line);
    }
    Line();
  }

  void Header() {
    Line("# Timing benchmarks");
    Line();
    Line(
        "Every benchmark of the suite beside its reference, measured in the same run: the "
        "machine's fp32 peak (a register-only FMA loop), the bare `mj_step` loop, and the "
        "PyTorch peer scripts. Made by:");
    Line();
    Line("    " + c_.command);
    Line();
    Line(fmt::format("- Date: {}; commit `{}`; the run took {:.0f} s.", c_.date_utc, c_.commit,
                     c_.wall_s));
    Line(fmt::format("- Machine: {}.", c_.machine));
    std::string load = fmt::format("- Load average (1, 5, 15 min): {} before, {} after",
                                   c_.load_before, c_.load_after);
    if (c_.other_cpu_s >= 0 && c_.wall_s > 0)
      load += fmt::format(
          "; other processes used {:.0f} CPU-s during the run ({:.0f}% of the machine's {} "
          "cores)",
          c_.other_cpu_s, 100 * c_.other_cpu_s / (c_.wall_s * std::max(1, c_.cores)), c_.cores);
    Line(load + ".");
    // Busy: other processes took more than a tenth of the cores during the run, when that was
    // measured; else (no measurement) a 1-minute load average above a quarter of the cores
    // before it. The load average decays over minutes, so after other work stops it still
    // reads high while the machine is idle: the measurement decides when there is one.
    bool busy = false;
    if (c_.other_cpu_s >= 0 && c_.wall_s > 0 && c_.cores > 0) {
      busy = c_.other_cpu_s > 0.1 * c_.wall_s * c_.cores;
    } else {
      double before = kNaN;
      try {
        before = std::stod(c_.load_before);
      } catch (const std::exception&) {
      }
      busy = std::isfinite(before) && c_.cores > 0 && before > 0.25 * c_.cores;
    }
    if (busy)
      Line(
          "  **The machine was not idle**: every timing, the 2-thread ones most, is slower and "
          "noisier than on a quiet machine; re-run the command above on one to compare.");
    std::string threads;
    for (int t : c_.threads) threads += (threads.empty() ? "" : ", ") + std::to_string(t);
    Line(fmt::format("- Threads: {}.", threads));
    Line(
        fmt::format("- Measurement: {}. Values are medians over the repetitions; \"spread\" "
                    "is (max − min) / median of the afbench value.",
                    c_.measurement));
    Line(fmt::format("- Every benchmark process (C++ and PyTorch) ran with `{}`.", c_.child_env));
    if (c_.torch_note.empty())
      Line(fmt::format(
          "- PyTorch peers: torch {} from /usr/bin/python3{}, `OMP_NUM_THREADS` = "
          "the row's thread count{}.",
          c_.torch_version, blas_.empty() ? "" : ", BLAS " + blas_,
          c_.torch_env.empty() ? ""
                               : ", `" + c_.torch_env +
                                     "` (OpenMP waits spin briefly, then sleep, as afbench's own "
                                     "thread team does" +
                                     (c_.torch_env.find("OPENBLAS_CORETYPE") != std::string::npos
                                          ? "; OpenBLAS picks its kernels for the CPU it "
                                            "detects, whatever core type the machine's "
                                            "environment names"
                                          : "") +
                                     ")"));
    else
      Line(fmt::format("- PyTorch peers: not run ({}).", c_.torch_note));
    Line(fmt::format(
        "- Raw data: the Google Benchmark JSON and the peers' output in [`{0}/`]({0}/).",
        c_.json_dir));
    Line();
  }

  void Peak() {
    if (peak_.empty()) return;
    Line("## fp32 peak (reference for \"% of fp32 peak\")");
    Line();
    Line(
        fmt::format("`BM_Fp32Peak` in nn_bench: independent FMA chains held in registers, one "
                    "chain per register, no memory traffic; {}. {}",
                    PeakIsa(), RawLink("peak")));
    Line();
    Line("| threads | GFLOP/s (wall) | spread | per thread | vs 1 thread | GFLOP per CPU-second |");
    Line("|---|---:|---:|---:|---:|---:|");
    for (const auto& [t, g] : peak_) {
      const double one = peak_.count(1) ? peak_.at(1) : kNaN;
      const Case* p = peak_case_.at(t);
      // FLOPs per iteration / CPU seconds per iteration: the loop's rate while it had a core
      const double per_cpu = g * p->real_s.median() / p->cpu_s.median();
      Line(fmt::format("| {} | {} | {} | {} | {} | {} |", t, Gflops(g), Spread(p->stat("GFLOP/s")),
                       Gflops(g / t), t == 1 ? "—" : Ratio(g / one), Gflops(per_cpu)));
    }
    Line();
    Line(
        "The wall-clock rate is the reference (every afbench figure is wall-clock). GFLOP per "
        "CPU-second is the rate while the loop's threads were on a core; well above the wall "
        "rate means other processes took the cores during the run.");
    Line();
  }

  std::string PeakIsa() const {
    for (const auto& [t, p] : peak_case_) {
      const double lanes = p->counter("lanes");
      if (lanes == 16) return "AVX-512 (16 floats per FMA)";
      if (lanes == 8) return "AVX2 + FMA (8 floats per FMA)";
      if (std::isfinite(lanes)) return fmt::format("{} floats per FMA", lanes);
    }
    return "vector width unknown";
  }

  void Env() {
    if (!Ran("env")) return;
    Line("## Environments: `BatchedEnv::Step` vs the bare `mj_step` loop");
    Line();
    Line(fmt::format(
        "env_bench. afbench = `BM_Env_Step/<env>/num_envs:N/threads:T`, N envs stepped by T "
        "OpenMP threads with random actions and autoresets; reference = "
        "`BM_Env_BareMjStep/<env>/num_envs:N`, the same model and N `mjData`, frame_skip × "
        "`mj_step` per env step, one thread, no env logic. Both in env steps/s; ratio = Step / "
        "bare (> 1 at 2 threads is the parallel speed-up over the 1-thread ceiling). {}",
        RawLink("env")));
    Line();
    std::vector<Row> rows;
    std::vector<std::string> envs;
    for (const Case& c : Suite("env"))
      if (c.family == "BM_Env_Step" && !c.pos.empty() &&
          std::find(envs.begin(), envs.end(), c.pos[0]) == envs.end())
        envs.push_back(c.pos[0]);
    for (const std::string& e : envs) {
      std::set<int> ns;
      for (const Case& c : Suite("env"))
        if (c.family == "BM_Env_Step" && !c.pos.empty() && c.pos[0] == e)
          ns.insert(c.arg("num_envs"));
      for (int n : ns)
        for (int t : c_.threads) {
          const Case* step = Find("env", "BM_Env_Step", {{"num_envs", n}, {"threads", t}}, e);
          if (step == nullptr) continue;
          const Case* bare = Find("env", "BM_Env_BareMjStep", {{"num_envs", n}}, e);
          Row r;
          r.label = fmt::format("{}, N = {}", e, n);
          r.threads = t;
          const double s = step->counter("items_per_second");
          r.value = Grouped(s);
          r.spread = Spread(step->stat("items_per_second"));
          const double b = bare ? bare->counter("items_per_second") : kNaN;
          r.reference = Grouped(b);
          r.ratio = Ratio(s / b);
          rows.push_back(r);
        }
    }
    Table({"env, num_envs", "threads", "Step (steps/s)", "spread", "bare mj_step loop (steps/s)",
           "Step / bare", "GFLOP/s", "% of fp32 peak"},
          rows);
  }

  void Nn() {
    if (!Ran("nn")) return;
    Line("## nn: one Linear layer, 256 × 256 on a batch of 256 (oneDNN and Eigen GEMM kernels)");
    Line();
    Line(
        fmt::format("nn_bench `BM_Linear_*`; reference = the fp32 peak at the same thread "
                    "count (ratio = GFLOP/s / peak). {}",
                    RawLink("nn")));
    Line();
    std::vector<Row> rows;
    for (const Case& c : Suite("nn")) {
      if (c.family.rfind("BM_Linear_", 0) != 0) continue;
      Row r;
      r.label = c.family == "BM_Linear_Forward"    ? "Linear forward (1 GEMM)"
                : c.family == "BM_Linear_Backward" ? "Linear backward (dW + dx, 2 GEMMs)"
                                                   : c.family;
      r.label += KernelSuffix(c.arg("onednn"));
      r.threads = 1;
      r.value = Seconds(c.real_s.median());
      r.spread = Spread(&c.real_s);
      const double g = c.counter("GFLOP/s");
      r.reference = peak_.count(1) ? Gflops(peak_.at(1)) + " GFLOP/s" : "—";
      r.ratio = peak_.count(1) ? Ratio(g / peak_.at(1)) : "—";
      r.gflops = Gflops(g);
      r.pct = Pct(g, 1);
      rows.push_back(r);
    }
    Table({"benchmark", "threads", "time per call", "spread", "fp32 peak", "of peak", "GFLOP/s",
           "% of fp32 peak"},
          rows);
  }

  std::string TorchRef(double seconds) const {
    if (!c_.torch_note.empty()) return "not run";
    return Seconds(seconds);
  }

  void Sac() {
    if (!Ran("sac")) return;
    Line("## SAC update vs PyTorch");
    Line();
    Line(fmt::format(
        "nn_bench `BM_Sac_*` (obs 17, act 6, batch 256, actor and twin critics 256-256, SB3 "
        "defaults; \"guided\" adds AF-Guide's Q_g critic); reference = "
        "`suite/bench/sac_update_torch.py`, the same update in PyTorch on one fixed batch. "
        "Time per update; ratio = PyTorch time / afbench time (> 1: afbench is faster). {} {}",
        RawLink("sac"), RawLink("sac_torch")));
    Line();
    std::vector<Row> rows;
    const std::vector<std::pair<std::string, std::string>> kinds = {
        {"BM_Sac_Update", "torch_sac_update"},
        {"BM_Sac_UpdateGuided", "torch_sac_update_guided"},
        {"BM_Sac_TrainStep", ""}};
    // onednn:1 = oneDNN's sgemm (the default kernel), onednn:0 = Eigen's (nn_bench times both;
    // benchmark files from before the argument have neither and count as one kernel).
    for (const auto& [family, peer] : kinds)
      for (int t : c_.threads)
        for (int kernel : {1, 0, -1}) {
          const Case* c = Find("sac", family, {{"threads", t}, {"onednn", kernel}});
          if (c == nullptr) continue;
          Row r;
          r.label = family == "BM_Sac_Update"         ? "SAC update"
                    : family == "BM_Sac_UpdateGuided" ? "SAC update, guided"
                                                      : "SAC TrainStep (sample + update)";
          r.label += KernelSuffix(kernel);
          r.threads = t;
          const double s = c->real_s.median();
          r.value = Seconds(s);
          r.spread = Spread(&c->real_s);
          if (peer.empty()) {
            r.reference = "—";
            r.ratio = "—";
          } else {
            auto it = sac_torch_.find({peer, t});
            const double ref = it == sac_torch_.end() ? kNaN : it->second.median();
            r.reference = TorchRef(ref);
            r.ratio = c_.torch_note.empty() ? Ratio(ref / s) : "—";
          }
          r.gflops = Gflops(c->counter("GFLOP/s"));
          r.pct = Pct(c->counter("GFLOP/s"), t);
          rows.push_back(r);
        }
    Table({"benchmark", "threads", "afbench (per update)", "spread", "PyTorch (per update)",
           "speed-up", "GFLOP/s", "% of fp32 peak"},
          rows);
  }

  // A per-thread-count peer's number `key` at `threads` (NaN when that run or key is missing).
  static double PeerValue(const std::map<int, json>& peer, int threads, const std::string& key) {
    auto it = peer.find(threads);
    if (it == peer.end() || !it->second.contains(key) || !it->second[key].is_number()) return kNaN;
    return it->second[key].get<double>();
  }
  double PlannerTorch(int threads, const std::string& key) const {
    return PeerValue(planner_torch_, threads, key);
  }

  void Planner() {
    if (!Ran("planner")) return;
    Line("## AFDT planner (AF-Guide) vs PyTorch");
    Line();
    Line(fmt::format(
        "planner_bench; reference = `suite/bench/afdt_torch.py`, the same model in PyTorch "
        "(3 blocks × 128, K 20, state dim 17). Training: one AdamW update on a batch of 64, "
        "ratio = afbench steps/s / PyTorch steps/s. Planning: Plan + Observe per env step with "
        "the window sliding, µs per env; PyTorch recomputes the window as the reference code "
        "does; ratio = PyTorch time / afbench time (> 1: afbench is faster). 1-block rows have "
        "no peer. {} {} {}",
        RawLink("planner"), RawLink("planner_torch_t1"), RawLink("planner_torch_t2")));
    Line();
    std::vector<Row> rows;
    for (int t : c_.threads) {
      const Case* c = Find("planner", "BM_Planner_TrainStep", {{"threads", t}});
      if (c == nullptr) continue;
      Row r;
      r.label = "AFDT training step (3 blocks, batch 64)";
      r.threads = t;
      const double s = c->counter("steps_per_s");
      r.value = Sig3(s) + " steps/s";
      r.spread = Spread(c->stat("steps_per_s"));
      const double ref = PlannerTorch(t, "train_steps_per_s");
      r.reference = c_.torch_note.empty() ? Sig3(ref) + " steps/s" : "not run";
      r.ratio = c_.torch_note.empty() ? Ratio(s / ref) : "—";
      r.gflops = Gflops(c->counter("GFLOP/s"));
      r.pct = Pct(c->counter("GFLOP/s"), t);
      rows.push_back(r);
    }
    // parts 2: one env's window columns in two parts (AfdtPlannerOptions::token_parts)
    for (int parts : {1, 2})
      for (int mode : {1, 0, 2})
        for (int blocks : {1, 3})
          for (int t : c_.threads)
            for (int n : {1, 8, 64}) {
              if (parts == 2 && (mode != 1 || blocks != 3 || n != 1)) continue;
              const Case* c = Find("planner", "BM_Planner_Plan",
                                   {{"N", n},
                                    {"blocks", blocks},
                                    {"incremental", mode},
                                    {"threads", t},
                                    {"parts", parts}});
              if (c == nullptr && parts == 1)  // JSON from before the parts argument
                c = Find("planner", "BM_Planner_Plan",
                         {{"N", n}, {"blocks", blocks}, {"incremental", mode}, {"threads", t}});
              if (c == nullptr) continue;
              Row r;
              const char* how = mode == 1   ? "exact KV cache"
                                : mode == 0 ? "recompute window"
                                            : "sliding cache (approximate)";
              r.label =
                  fmt::format("AFDT plan, {} block{}, {}, N = {}{}", blocks, blocks > 1 ? "s" : "",
                              how, n, parts > 1 ? ", columns in 2 parts" : "");
              r.threads = t;
              const double us = c->counter("us_per_env");
              r.value = Sig3(us) + " µs/env";
              r.spread = Spread(c->stat("us_per_env"));
              if (blocks == 3) {
                const double ref = PlannerTorch(t, fmt::format("plan_N{}_us_per_env", n));
                r.reference = c_.torch_note.empty() ? Sig3(ref) + " µs/env" : "not run";
                r.ratio = c_.torch_note.empty() ? Ratio(ref / us) : "—";
              } else {
                r.reference = "—";
                r.ratio = "—";
              }
              rows.push_back(r);
            }
    Table({"benchmark", "threads", "afbench", "spread", "PyTorch", "ratio", "GFLOP/s",
           "% of fp32 peak"},
          rows);
  }

  void Tt() {
    if (!Ran("tt")) return;
    Line("## AFTT planner (AF-Guide[TT]) beside AFDT");
    Line();
    Line(fmt::format(
        "tt_bench (state dim 17: 19 tokens per transition, GPT 4 layers × 4 heads × 128). "
        "Training: one AdamW update on a batch of 64 windows of 10 transitions (189 tokens), "
        "reference = `suite/bench/aftt_torch.py`, the same network and update in PyTorch; "
        "speed-up = afbench steps/s / PyTorch steps/s; GFLOP/s counts the forward's products "
        "and attention, three times (forward and backward). Planning: beam search per env step, "
        "reference = `BM_Afdt_Plan` (the AFDT planner, 3 blocks, exact KV cache) at the same N "
        "and threads in the same process; ratio = AFTT time / AFDT time; GFLOP/s counts every "
        "fed token's products, heads and attention over the keys it reads. {} {} {}",
        RawLink("tt"), RawLink("tt_torch_t1"), RawLink("tt_torch_t2")));
    Line();
    std::vector<Row> train;
    for (int t : c_.threads) {
      const Case* c = Find("tt", "BM_Tt_TrainStep", {{"threads", t}});
      if (c == nullptr) continue;
      Row r;
      r.label = "AFTT training step (batch 64, 10 transitions)";
      r.threads = t;
      const double s = c->counter("steps_per_s");
      r.value = Sig3(s) + " steps/s";
      r.spread = Spread(c->stat("steps_per_s"));
      const double ref = PeerValue(tt_torch_, t, "train_steps_per_s");
      r.reference = std::isfinite(ref) ? Sig3(ref) + " steps/s" : "not run";
      r.ratio = std::isfinite(ref) ? Ratio(s / ref) : "—";
      r.gflops = Gflops(c->counter("GFLOP/s"));
      r.pct = Pct(c->counter("GFLOP/s"), t);
      train.push_back(r);
    }
    if (!train.empty()) {
      Table({"benchmark", "threads", "afbench", "spread", "PyTorch", "speed-up", "GFLOP/s",
             "% of fp32 peak"},
            train);
      Line();
    }
    std::vector<Row> rows;
    for (const Case& c : Suite("tt")) {
      if (c.family != "BM_Tt_Plan" || !Wanted(c.threads())) continue;
      Row r;
      const int context = c.arg("context");
      const int weights = c.arg("weights", 0);
      r.label =
          fmt::format("AFTT plan, beam {} × {}, horizon {}, search every {}, past {}, N = {}{}",
                      c.arg("beam"), c.arg("expand"), c.arg("horizon"), c.arg("replan"),
                      context < 0 ? std::string("all") : std::to_string(context), c.arg("N"),
                      weights == 1   ? ", bf16 weights"
                      : weights == 2 ? ", fp16 weights"
                                     : "");
      r.threads = c.threads();
      const double us = c.counter("us_per_env");
      r.value = Seconds(us * 1e-6) + "/env";
      r.spread = Spread(c.stat("us_per_env"));
      const Case* afdt = Find("tt", "BM_Afdt_Plan", {{"N", c.arg("N")}, {"threads", c.threads()}});
      const double ref = afdt ? afdt->counter("us_per_env") : kNaN;
      r.reference = afdt ? Seconds(ref * 1e-6) + "/env" : "—";
      r.ratio = Ratio(us / ref);
      r.gflops = Gflops(c.counter("GFLOP/s"));
      r.pct = Pct(c.counter("GFLOP/s"), c.threads());
      rows.push_back(r);
    }
    Table({"benchmark", "threads", "afbench", "spread", "AFDT plan (same N)", "AFTT / AFDT",
           "GFLOP/s", "% of fp32 peak"},
          rows);
  }

  const BenchContext& c_;
  const BenchInputs& in_;
  std::map<std::string, std::vector<Case>> suites_;
  std::map<int, double> peak_;
  std::map<int, const Case*> peak_case_;
  std::map<std::pair<std::string, int>, Stat> sac_torch_;
  std::map<int, json> planner_torch_;
  std::map<int, json> tt_torch_;
  std::string blas_;  // from the SAC peer's report of its mapped libraries
  std::string out_;
};

}  // namespace

std::string RenderBenchTable(const BenchContext& context, const BenchInputs& inputs) {
  return Renderer(context, inputs).Render();
}

}  // namespace afb::reports
