#include "reports/report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/provenance.h"
#include "envs/maze_layout.h"
#include "reports/aggregate.h"

namespace afb::reports {
namespace {

namespace fs = std::filesystem;

// The paper's ablation views: AF-Guide against each variant, and what the variant changes.
struct Ablation {
  const char* other;
  const char* differs;
};
const Ablation kAblations[] = {
    {"SAC", "no guidance (plain SAC)"},
    {"AF-Guide[SAC]", "r_g summed into the env reward instead of its own critic Q_g"},
    {"AF-Guide[Imi]", "planner without returns-to-go (AF-Imitation)"},
    {"AF-Guide[TT]", "trajectory-transformer planner (AFTT) instead of AFDT"},
};

double Mean(const std::vector<double>& v) {
  if (v.empty()) return NAN;
  double s = 0;
  for (double x : v) s += x;
  return s / v.size();
}

// "2.0M", "150k", "900".
std::string Steps(double n) {
  if (n >= 1e6) return fmt::format("{:g}M", n / 1e6);
  if (n >= 1e3) return fmt::format("{:g}k", n / 1e3);
  return fmt::format("{:g}", n);
}

std::string Duration(double s) {
  if (!(s >= 0)) return "—";
  if (s < 60) return fmt::format("{:.1f}s", s);
  if (s < 3600) return fmt::format("{}m{:02d}s", int(s) / 60, int(s) % 60);
  return fmt::format("{}h{:02d}m", int(s) / 3600, int(s) % 3600 / 60);
}

// "0-3" for consecutive seeds, else "0, 2, 5".
std::string SeedList(std::vector<int> seeds) {
  std::sort(seeds.begin(), seeds.end());
  seeds.erase(std::unique(seeds.begin(), seeds.end()), seeds.end());
  if (seeds.empty()) return "none";
  if (seeds.size() > 2 && seeds.back() - seeds.front() == int(seeds.size()) - 1)
    return fmt::format("{}-{}", seeds.front(), seeds.back());
  std::string s;
  for (int x : seeds) s += fmt::format("{}{}", s.empty() ? "" : ", ", x);
  return s;
}

std::string Join(const std::set<std::string>& values, const char* empty) {
  std::string s;
  for (const auto& v : values) s += (s.empty() ? "" : "/") + v;
  return s.empty() ? empty : s;
}

std::vector<const RunInfo*> RunsOf(const ReportData& d, const std::string& task,
                                   const std::string& method = "") {
  std::vector<const RunInfo*> out;
  for (const RunInfo& r : d.runs)
    if (r.task == task && (method.empty() || r.method == method)) out.push_back(&r);
  return out;
}

// Tasks in name order; methods of a task in paper order.
std::vector<std::string> Tasks(const ReportData& d) {
  std::set<std::string> t;
  for (const RunInfo& r : d.runs) t.insert(r.task);
  return {t.begin(), t.end()};
}
std::vector<std::string> Methods(const ReportData& d, const std::string& task) {
  std::set<std::string> m;
  for (const RunInfo& r : d.runs)
    if (r.task == task) m.insert(r.method);
  std::vector<std::string> v(m.begin(), m.end());
  std::stable_sort(v.begin(), v.end(), [](const std::string& a, const std::string& b) {
    return MethodRank(a) < MethodRank(b);
  });
  return v;
}

// Score when the task's runs logged one, else the raw return.
std::string TaskMetric(const ReportData& d, const std::string& task) {
  for (const MetricRow& r : d.rows)
    if (r.task == task && r.metric == kReportEvalScore) return kReportEvalScore;
  return kReportEvalReturn;
}
std::string MetricUnit(const std::string& metric) {
  return metric == kReportEvalScore ? "normalized score (D4RL ×100)" : "return";
}

std::vector<MetricRow> RowsOf(const ReportData& d, const std::string& task) {
  std::vector<MetricRow> out;
  for (const MetricRow& r : d.rows)
    if (r.task == task) out.push_back(r);
  return out;
}

// "preset quick · seeds 0-2 · 100k env steps": the curve plots' subtitle.
std::string ShortProtocol(const std::vector<const RunInfo*>& runs) {
  std::set<std::string> presets;
  std::vector<int> seeds;
  int64_t hi = 0;
  for (const RunInfo* r : runs) {
    presets.insert(r->preset.empty() ? "unrecorded" : r->preset);
    seeds.push_back(r->seed);
    hi = std::max(hi, r->steps_done);
  }
  return fmt::format("preset {} · seeds {} · {} env steps", Join(presets, "unrecorded"),
                     SeedList(seeds), Steps(hi));
}

// The protocol line stated under every table: preset, steps, seeds, eval, machine.
std::string Protocol(const std::vector<const RunInfo*>& runs) {
  std::set<std::string> presets, budgets, evals, commits;
  std::vector<int> seeds;
  int64_t lo = std::numeric_limits<int64_t>::max(), hi = 0;
  for (const RunInfo* r : runs) {
    presets.insert(r->preset.empty() ? "unrecorded" : r->preset);
    if (r->total_steps > 0) budgets.insert(std::to_string(r->total_steps));
    if (r->eval_every > 0)
      evals.insert(fmt::format("every {} ({} episodes)", r->eval_every, r->eval_episodes));
    if (!r->commit.empty()) commits.insert(r->commit);
    seeds.push_back(r->seed);
    lo = std::min(lo, r->steps_done);
    hi = std::max(hi, r->steps_done);
  }
  const std::string ran = runs.empty() ? "0"
                          : lo == hi   ? std::to_string(hi)
                                       : fmt::format("{}-{}", lo, hi);
  return fmt::format(
      "_preset {} · env steps run {} (budget {}) · seeds {} · eval {} · {} · commit {}_\n",
      Join(presets, "unrecorded"), ran, Join(budgets, "unrecorded"), SeedList(seeds),
      Join(evals, "unrecorded"), MachineDescription(), Join(commits, "unrecorded"));
}

std::string Stat(const SeedStat& s) { return fmt::format("{:.1f} ± {:.1f}", s.mean, s.std); }
std::string Iqm(const SeedStat& s) {
  return fmt::format("{:.1f} [{:.1f}, {:.1f}]", s.iqm, s.iqm_lo, s.iqm_hi);
}

const MethodSummary* FindSummary(const std::vector<MethodSummary>& v, const std::string& method) {
  for (const MethodSummary& m : v)
    if (m.method == method) return &m;
  return nullptr;
}

// Mean over a run's rows of one metric (NaN if none).
double RunMean(const ReportData& d, const RunInfo& run, const char* metric) {
  std::vector<double> v;
  for (const MetricRow& r : d.rows)
    if (r.task == run.task && r.method == run.method && r.seed == run.seed && r.metric == metric)
      v.push_back(r.value);
  return Mean(v);
}

std::string Number(double x, const char* fmt_spec) {
  return std::isfinite(x) ? fmt::format(fmt::runtime(fmt_spec), x) : std::string("—");
}

std::string Header(const ReportOptions& o, const std::string& what) {
  char date[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof(date), "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  std::string s = fmt::format("# {}: {}\n\n", o.title, what);
  s += fmt::format("- generated {}{}\n", date,
                   o.command.empty() ? "" : fmt::format(" from `{}`", o.command));
  s += fmt::format("- machine: {}\n", MachineDescription());
  return s;
}

// A maze drawn in "cell units": (row, col) of the layout, fractional inside a cell.
struct MazeFrame {
  const envs::MazeLayout* layout = nullptr;
  bool antmaze = false;
  // (x, y) of the data -> (col_f, row_f), each cell [c, c+1) x [r, r+1).
  std::pair<double, double> ToCell(double x, double y) const {
    if (antmaze) {
      const Eigen::Vector2d c00 = envs::AntMazeCellCenter(*layout, {0, 0});
      return {(x - c00.x()) / envs::kAntMazeScaling + 0.5,
              (y - c00.y()) / envs::kAntMazeScaling + 0.5};
    }
    const Eigen::Vector2d c00 = envs::Maze2dCellCenter({0, 0});  // x <-> row, y <-> column
    return {y - c00.y() + 0.5, x - c00.x() + 0.5};
  }
};

MazeFrame FrameFor(const std::string& env) {
  MazeFrame f;
  for (const char* size : {"umaze", "medium", "large"}) {
    if (env == fmt::format("maze2d-{}", size)) {
      f.layout = &envs::Maze2dLayout(size);
      return f;
    }
    if (env == fmt::format("antmaze-{}", size)) {
      f.layout = &envs::AntMazeLayout(size);
      f.antmaze = true;
      return f;
    }
  }
  Fail("env '{}' has no maze to draw trajectories on", env);
}

double ParseField(const std::string& s) {
  if (s.empty()) return NAN;
  return std::stod(s);
}

// ---------------------------------------------------------------------------------------------
// The paper's claims, checked against whatever runs are present.

enum class ClaimMetric { kAuc, kFinal, kSuccess };
enum class ClaimRelation { kBetter, kSimilar };  // `first` better than / similar to `second`

struct Claim {
  const char* quote;  // the paper's words (af-guide.tex)
  const char* first;
  const char* second;
  ClaimRelation relation;
  ClaimMetric metric;
  std::vector<const char*> tasks;  // task-name prefixes the claim covers
};

const std::vector<Claim>& PaperClaims() {
  static const std::vector<Claim> claims = {
      {"AF-Guide outperforms SAC in all evaluated locomotion and ball maze environments in "
       "terms of learning speed",
       "AF-Guide",
       "SAC",
       ClaimRelation::kBetter,
       ClaimMetric::kAuc,
       {"halfcheetah", "hopper", "walker2d", "maze2d"}},
      {"SAC struggles to complete Antmaze-Umaze, AF-Guide solves it (80% success rate with the "
       "Antmaze-Umaze dataset, 60% with Antmaze-Umaze-Diverse, at 1M steps)",
       "AF-Guide",
       "SAC",
       ClaimRelation::kBetter,
       ClaimMetric::kSuccess,
       {"antmaze-umaze"}},
      {"AF-Guide[SAC] (r_g added to the env reward) does not work in Halfcheetah and Walker2d: "
       "worse than AF-Guide",
       "AF-Guide",
       "AF-Guide[SAC]",
       ClaimRelation::kBetter,
       ClaimMetric::kFinal,
       {"halfcheetah", "walker2d"}},
      {"AF-Guide[SAC] performs similarly to SAC in Maze2d-Medium",
       "AF-Guide[SAC]",
       "SAC",
       ClaimRelation::kSimilar,
       ClaimMetric::kFinal,
       {"maze2d-medium"}},
      {"AF-Guide[Imi] performs worse than AF-Guide in Walker2d and Maze2d-Large (medium-replay "
       "data for Walker2d)",
       "AF-Guide",
       "AF-Guide[Imi]",
       ClaimRelation::kBetter,
       ClaimMetric::kFinal,
       {"walker2d", "maze2d-large"}},
      {"AF-Guide[Imi] is close to AF-Guide in Halfcheetah (medium-replay data)",
       "AF-Guide[Imi]",
       "AF-Guide",
       ClaimRelation::kSimilar,
       ClaimMetric::kFinal,
       {"halfcheetah"}},
      {"AF-Guide[TT] performs worse than AF-Guide in Halfcheetah",
       "AF-Guide",
       "AF-Guide[TT]",
       ClaimRelation::kBetter,
       ClaimMetric::kFinal,
       {"halfcheetah"}},
      {"AF-Guide[TT] has a clear advantage over AF-Guide in Hopper and Walker2d",
       "AF-Guide[TT]",
       "AF-Guide",
       ClaimRelation::kBetter,
       ClaimMetric::kFinal,
       {"hopper", "walker2d"}},
  };
  return claims;
}

// "similar": the difference of means within this fraction of the second method's mean.
constexpr double kSimilarMargin = 0.10;

bool CoversTask(const Claim& c, const std::string& task) {
  for (const char* prefix : c.tasks)
    if (task.rfind(prefix, 0) == 0) return true;
  return false;
}

}  // namespace

std::string ClaimsMarkdown(const ReportData& d, const ReportOptions& o) {
  std::string md = Header(o, "the paper's claims against these runs");
  md += fmt::format(
      "- each row compares two methods on one task by the difference of their means over seeds, "
      "with a 95% Welch t interval (unequal variances, Welch-Satterthwaite degrees of freedom), "
      "which stays honest at the 3 to 5 seeds a study has\n"
      "- learning speed = AUC (time-averaged score over the run); final = mean of each seed's "
      "last {} evaluations; success = final success rate\n"
      "- verdict for \"better\": **supported** when the interval lies above 0, **contradicted** "
      "when below, otherwise *not resolved at n seeds* with the sign of the mean difference; "
      "for \"similar\" (within ±{:.0f}% of the second method's mean): **supported** when the "
      "whole interval lies inside that margin, **contradicted** when it excludes 0 and leaves "
      "the margin, otherwise *not resolved at n seeds*; an interval that contains 0 never "
      "supports a claim\n"
      "- the runs use afbench's own datasets and budgets (see each row's protocol), not the "
      "paper's 1M steps and 4 seeds unless stated\n\n",
      o.last_k, 100 * kSimilarMargin);
  const std::vector<std::string> tasks = Tasks(d);
  int index = 0;
  for (const Claim& c : PaperClaims()) {
    ++index;
    md += fmt::format("## Claim {}: {}\n\n", index, c.quote);
    std::string rows;
    int supported = 0, contradicted = 0, unresolved = 0;
    for (const std::string& task : tasks) {
      if (!CoversTask(c, task)) continue;
      const std::vector<MetricRow> task_rows = RowsOf(d, task);
      const std::string m =
          c.metric == ClaimMetric::kSuccess ? kReportEvalSuccess : TaskMetric(d, task);
      const std::vector<MethodSummary> sums = Summaries(task_rows, m, o.last_k, 0);
      const MethodSummary* a = FindSummary(sums, c.first);
      const MethodSummary* b = FindSummary(sums, c.second);
      if (a == nullptr || b == nullptr) continue;
      const SeedStat& sa = c.metric == ClaimMetric::kAuc ? a->auc : a->final_value;
      const SeedStat& sb = c.metric == ClaimMetric::kAuc ? b->auc : b->final_value;
      const DifferenceInterval diff = WelchDifference(sa.per_seed, sb.per_seed);
      const std::string at_n = fmt::format("at {} + {} seeds", a->seeds.size(), b->seeds.size());
      std::string verdict;
      if (a->seeds.size() < 2 || b->seeds.size() < 2) {
        verdict = "*not resolved* (needs 2 or more seeds of each method)";
        ++unresolved;
      } else if (c.relation == ClaimRelation::kBetter) {
        if (diff.lo > 0) {
          verdict = "**supported**";
          ++supported;
        } else if (diff.hi < 0) {
          verdict = "**contradicted**";
          ++contradicted;
        } else {
          verdict = diff.diff == 0 ? fmt::format("*not resolved {}* (no difference)", at_n)
                                   : fmt::format("*not resolved {}* (mean difference {})", at_n,
                                                 diff.diff > 0 ? "in the claimed direction"
                                                               : "against the claim");
          ++unresolved;
        }
      } else {
        const double margin = kSimilarMargin * std::abs(sb.mean);
        if (diff.lo >= -margin && diff.hi <= margin) {
          verdict = fmt::format("**supported** (within ±{:.{}f})", margin,
                                c.metric == ClaimMetric::kSuccess ? 2 : 1);
          ++supported;
        } else if (diff.lo > 0 || diff.hi < 0) {
          verdict = fmt::format("**contradicted** ({} is {})", c.first,
                                diff.diff > 0 ? "better" : "worse");
          ++contradicted;
        } else {
          verdict = fmt::format("*not resolved {}*", at_n);
          ++unresolved;
        }
      }
      const char* quantity = m == kReportEvalScore ? "score" : "return";
      const std::string what = c.metric == ClaimMetric::kSuccess ? "success rate"
                               : c.metric == ClaimMetric::kAuc ? fmt::format("AUC of {}", quantity)
                                                               : fmt::format("final {}", quantity);
      const int digits = c.metric == ClaimMetric::kSuccess ? 2 : 1;
      rows += fmt::format(
          "| {} | {} | {:.{}f} ± {:.{}f} ({}) | {:.{}f} ± {:.{}f} ({}) | {:+.{}f} "
          "[{:+.{}f}, {:+.{}f}] | {} | {} |\n",
          task, what, sa.mean, digits, sa.std, digits, a->seeds.size(), sb.mean, digits, sb.std,
          digits, b->seeds.size(), diff.diff, digits, diff.lo, digits, diff.hi, digits, verdict,
          ShortProtocol(RunsOf(d, task)));
    }
    if (rows.empty()) {
      md += "Not tested here: no task it covers has runs of both methods.\n\n";
      continue;
    }
    md += fmt::format(
        "| task | metric | {} mean ± std (seeds) | {} mean ± std (seeds) | "
        "difference [95% t interval] | verdict | protocol |\n",
        c.first, c.second);
    md += "|---|---|---|---|---|---|---|\n" + rows + "\n";
    md += fmt::format("{} of {} task(s) support it, {} contradicted, {} not resolved.\n\n",
                      supported, supported + contradicted + unresolved, contradicted, unresolved);
  }
  return md;
}

std::vector<std::string> FindRunFolders(const std::vector<std::string>& roots) {
  std::set<std::string> dirs;
  for (const std::string& root : roots) {
    if (!fs::is_directory(root)) Fail("no such run folder: {}", root);
    if (fs::exists(fs::path(root) / "progress.csv")) {
      dirs.insert(fs::path(root).lexically_normal().string());
      continue;
    }
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(root, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
      if (it->path().filename() == "progress.csv")
        dirs.insert(it->path().parent_path().lexically_normal().string());
    if (ec) Fail("cannot read {}: {}", root, ec.message());
  }
  return {dirs.begin(), dirs.end()};
}

ReportData LoadRunFolders(const std::vector<std::string>& run_dirs) {
  ReportData d;
  for (const std::string& dir : run_dirs) {
    if (fs::exists(dir + "/failed.json")) {  // a diverged run: its rows are not scores
      const auto f = nlohmann::json::parse(ReadFile(dir + "/failed.json"), nullptr, false);
      const bool ok = f.is_object();
      d.diverged.push_back(fmt::format(
          "{}: {} at env step {} ({} {})", dir, ok ? f.value("reason", "failed") : "failed",
          ok ? f.value("step", int64_t{0}) : 0, ok ? f.value("quantity", "") : "",
          ok ? f.value("value", "") : ""));
      continue;
    }
    std::vector<MetricRow> rows = ReadMetrics(dir + "/progress.csv");
    RunInfo run;
    run.dir = dir;
    // Identity from the rows; config.json fills it in for a run without rows yet.
    nlohmann::json config;
    if (fs::exists(dir + "/config.json")) {
      config = nlohmann::json::parse(ReadFile(dir + "/config.json"), nullptr, false);
      if (config.is_discarded()) Fail("{}/config.json is not valid JSON", dir);
    }
    auto str = [&](const char* k) {
      return config.contains(k) && config[k].is_string() ? config[k].get<std::string>() : "";
    };
    auto num = [&](const char* k) {
      return config.contains(k) && config[k].is_number() ? config[k].get<int64_t>() : int64_t{0};
    };
    run.env = str("env");
    run.preset = str("preset");
    run.commit = str("commit");
    run.total_steps = num("total_steps");
    run.eval_every = num("eval_every");
    run.eval_episodes = static_cast<int>(num("eval_episodes"));
    if (!rows.empty()) {
      run.task = rows.front().task;
      run.method = rows.front().method;
      run.seed = rows.front().seed;
    } else {
      continue;  // nothing to report yet
    }
    int64_t last_sps_step = 0;
    for (const MetricRow& r : rows) {
      if (r.task != run.task || r.method != run.method || r.seed != run.seed)
        Fail("{}/progress.csv mixes runs ({} {} seed {} and {} {} seed {})", dir, run.task,
             run.method, run.seed, r.task, r.method, r.seed);
      run.steps_done = std::max(run.steps_done, r.env_step);
      if (r.metric == kReportStepsPerSecond && r.value > 0) {
        run.wall_s += (r.env_step - last_sps_step) / r.value;
        last_sps_step = r.env_step;
      }
    }
    if (fs::exists(dir + "/checkpoint/LATEST")) {
      try {
        run.finished = run.total_steps > 0 &&
                       std::stoll(ReadFile(dir + "/checkpoint/LATEST")) >= run.total_steps;
      } catch (const std::exception&) {
      }
    }
    if (fs::exists(dir + "/pretrain.json")) {
      const auto p = nlohmann::json::parse(ReadFile(dir + "/pretrain.json"), nullptr, false);
      if (!p.is_discarded()) {
        run.planner = p.value("planner", "");
        run.planner_updates = p.value("updates", int64_t{0});
        run.pretrain_s = p.value("wall_s", -1.0);
      }
    }
    run.has_trajectories = fs::exists(dir + "/trajectories.csv");
    for (const RunInfo& other : d.runs)
      if (other.task == run.task && other.method == run.method && other.seed == run.seed)
        Fail("{} and {} both hold {} {} seed {}; report one of them", other.dir, dir, run.task,
             run.method, run.seed);
    d.rows.insert(d.rows.end(), rows.begin(), rows.end());
    d.runs.push_back(std::move(run));
  }
  std::sort(d.runs.begin(), d.runs.end(), [](const RunInfo& a, const RunInfo& b) {
    return std::tuple(a.task, MethodRank(a.method), a.method, a.seed) <
           std::tuple(b.task, MethodRank(b.method), b.method, b.seed);
  });
  return d;
}

std::vector<TrajectoryPoint> ReadTrajectories(const std::string& path) {
  std::istringstream in(ReadFile(path));
  std::string line;
  std::vector<TrajectoryPoint> out;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (lineno == 1) {
      if (line != "method,episode,step,x,y,goal_x,goal_y")
        Fail("{}: not a trajectories CSV (header '{}')", path, line);
      continue;
    }
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) f.push_back(cell);
    if (line.back() == ',') f.push_back("");
    if (f.size() != 7) Fail("{}:{}: expected 7 fields, found {}", path, lineno, f.size());
    try {
      out.push_back({f[0], std::stoi(f[1]), std::stoll(f[2]), ParseField(f[3]), ParseField(f[4]),
                     ParseField(f[5]), ParseField(f[6])});
    } catch (const std::exception&) {
      Fail("{}:{}: malformed row '{}'", path, lineno, line);
    }
  }
  return out;
}

std::string TrajectoriesSvg(const std::string& env, const std::string& title,
                            const std::vector<TrajectoryPanel>& panels,
                            const std::string& caption) {
  const MazeFrame frame = FrameFor(env);
  const envs::MazeLayout& maze = *frame.layout;
  // Panels side by side, each about 260 px wide.
  const double cell = 260.0 / maze.cols(), pw = cell * maze.cols(), ph = cell * maze.rows();
  const double gap = 20, top = 56, bottom = 34;
  const int n = std::max<int>(1, panels.size());
  const double W = std::max(gap + n * (pw + gap), 660.0), H = top + ph + bottom;
  std::string s = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0f}\" height=\"{:.0f}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
      "fill=\"white\"/>\n<text x=\"{}\" y=\"20\" font-size=\"14\">{}</text>\n",
      W, H, gap, title);
  s += fmt::format("<text x=\"{}\" y=\"{:.0f}\" fill=\"#444\">{}</text>\n", gap, H - 12,
                   !caption.empty() ? caption
                                    : "lines: final evaluation episodes (episode 0 bold); dots: "
                                      "planner targets s̃(t+1) along episode 0; ring: start; "
                                      "star: goal");
  for (int p = 0; p < n; ++p) {
    const double ox = gap + p * (pw + gap), oy = top;
    auto X = [&](double col_f) { return ox + col_f * cell; };
    auto Y = [&](double row_f) { return oy + row_f * cell; };
    // walls, goal
    for (int r = 0; r < maze.rows(); ++r)
      for (int c = 0; c < maze.cols(); ++c)
        if (maze.IsWall({r, c}))
          s += fmt::format(
              "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" "
              "fill=\"#555\"/>\n",
              X(c), Y(r), cell, cell);
    s += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"none\" "
        "stroke=\"#222\"/>\n",
        ox, oy, pw, ph);
    if (!maze.goal_cells().empty()) {
      const envs::Cell g = maze.goal();
      s += fmt::format(
          "<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\" font-size=\"{:.0f}\" "
          "fill=\"#e8a000\">★</text>\n",
          X(g.col + 0.5), Y(g.row + 0.5) + 0.3 * cell * 0.6, cell * 0.6);
    }
    if (p >= static_cast<int>(panels.size())) {
      s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\">no trajectories</text>\n", ox, oy - 8);
      continue;
    }
    const TrajectoryPanel& panel = panels[p];
    const char* color = MethodColor(panel.method);
    std::map<int, std::vector<const TrajectoryPoint*>> episodes;
    for (const TrajectoryPoint& t : panel.points) episodes[t.episode].push_back(&t);
    s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" fill=\"{}\">{}{}</text>\n", ox, oy - 8, color,
                     panel.method,
                     panel.seed >= 0
                         ? fmt::format(" (seed {}, {} episodes)", panel.seed, episodes.size())
                         : std::string());
    // paths: episode 0 last so it is drawn on top
    for (auto it = episodes.rbegin(); it != episodes.rend(); ++it) {
      auto pts = it->second;
      std::sort(pts.begin(), pts.end(), [](const TrajectoryPoint* a, const TrajectoryPoint* b) {
        return a->step < b->step;
      });
      std::string line;
      for (const TrajectoryPoint* t : pts) {
        const auto [cf, rf] = frame.ToCell(t->x, t->y);
        line += fmt::format("{:.1f},{:.1f} ", X(cf), Y(rf));
      }
      const bool first = it->first == episodes.begin()->first;
      s += fmt::format(
          "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" "
          "stroke-opacity=\"{}\"/>\n",
          line, color, first ? 2.2 : 1.0, first ? 1.0 : 0.45);
      if (!pts.empty()) {
        const auto [cf, rf] = frame.ToCell(pts.front()->x, pts.front()->y);
        s += fmt::format(
            "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"4\" fill=\"white\" stroke=\"{}\" "
            "stroke-width=\"1.5\"/>\n",
            X(cf), Y(rf), color);
      }
      if (first) {  // planner targets, at most about 80 dots
        std::vector<const TrajectoryPoint*> goals;
        for (const TrajectoryPoint* t : pts)
          if (std::isfinite(t->goal_x) && std::isfinite(t->goal_y)) goals.push_back(t);
        const size_t stride = std::max<size_t>(1, goals.size() / 80);
        for (size_t i = 0; i < goals.size(); i += stride) {
          const auto [cf, rf] = frame.ToCell(goals[i]->goal_x, goals[i]->goal_y);
          s += fmt::format(
              "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"2.2\" fill=\"black\" "
              "fill-opacity=\"0.7\"/>\n",
              X(cf), Y(rf));
        }
      }
    }
  }
  s += "</svg>\n";
  return s;
}

std::string SummaryMarkdown(const ReportData& d, const ReportOptions& o) {
  std::string md = Header(o, "summary");
  md += fmt::format(
      "- final = mean of each seed's last {} evaluations; best = each seed's best evaluation; "
      "AUC = area under the learning curve divided by its step span (the time-averaged score); "
      "each as mean ± std over seeds and as the interquartile mean with a 95% stratified "
      "percentile-bootstrap interval ({} resamples)\n",
      o.last_k, o.bootstrap_samples);
  md += "- computed from the run folders' progress.csv rows alone\n\n";
  if (!d.diverged.empty()) {
    md += fmt::format(
        "**{} run(s) diverged and are not scored** (their folders hold "
        "failed.json):\n\n",
        d.diverged.size());
    for (const std::string& line : d.diverged) md += "- " + line + "\n";
    md += "\n";
  }

  std::map<std::string, std::vector<MethodSummary>> per_task;
  for (const std::string& task : Tasks(d)) {
    const std::string metric = TaskMetric(d, task);
    const std::vector<MetricRow> rows = RowsOf(d, task);
    std::vector<MethodSummary> sums = Summaries(rows, metric, o.last_k, o.bootstrap_samples);
    std::stable_sort(sums.begin(), sums.end(), [](const MethodSummary& a, const MethodSummary& b) {
      return MethodRank(a.method) < MethodRank(b.method);
    });
    std::vector<MethodSummary> success =
        Summaries(rows, kReportEvalSuccess, o.last_k, o.bootstrap_samples);
    per_task[task] = sums;

    md += fmt::format("## {}: {}\n\n", task, MetricUnit(metric));
    md += Protocol(RunsOf(d, task)) + "\n";
    md += fmt::format(
        "| method | seeds | env steps | final mean ± std | final IQM [95% CI] | best mean ± std | "
        "best IQM [95% CI] | AUC mean ± std | AUC IQM [95% CI] |{}\n",
        success.empty() ? "" : " final success rate |");
    md += fmt::format("|---|---|---|---|---|---|---|---|---|{}\n", success.empty() ? "" : "---|");
    for (const MethodSummary& m : sums) {
      std::string succ;
      if (!success.empty()) {
        const MethodSummary* s = FindSummary(success, m.method);
        succ =
            s ? fmt::format(" {:.2f} ± {:.2f} |", s->final_value.mean, s->final_value.std) : " — |";
      }
      md +=
          fmt::format("| {} | {} ({}) | {} | {} | {} | {} | {} | {} | {} |{}\n", m.method,
                      m.seeds.size(), SeedList(m.seeds), m.env_step, Stat(m.final_value),
                      Iqm(m.final_value), Stat(m.best), Iqm(m.best), Stat(m.auc), Iqm(m.auc), succ);
    }
    md += "\n";

    // The paper's ablation views, where both sides ran.
    const MethodSummary* guide = FindSummary(sums, "AF-Guide");
    std::string ablation;
    for (const Ablation& a : kAblations) {
      const MethodSummary* other = FindSummary(sums, a.other);
      if (guide == nullptr || other == nullptr) continue;
      ablation += fmt::format(
          "| AF-Guide vs {} | {} | {:.1f} vs {:.1f} ({:+.1f}) | {:.1f} vs {:.1f} ({:+.1f}) | "
          "{:.1f} vs {:.1f} ({:+.1f}) |\n",
          a.other, a.differs, guide->final_value.mean, other->final_value.mean,
          guide->final_value.mean - other->final_value.mean, guide->final_value.iqm,
          other->final_value.iqm, guide->final_value.iqm - other->final_value.iqm, guide->auc.mean,
          other->auc.mean, guide->auc.mean - other->auc.mean);
    }
    if (!ablation.empty()) {
      md += fmt::format("### {}: ablation views (AF-Guide against each variant)\n\n", task);
      md += Protocol(RunsOf(d, task)) + "\n";
      md +=
          "| comparison | the variant changes | final mean | final IQM | AUC mean |\n"
          "|---|---|---|---|---|\n" +
          ablation + "\n";
    }
    md += fmt::format("![{} learning curves](curves-{}.svg)\n\n", task, task);
    bool trajectories = false;
    for (const RunInfo* r : RunsOf(d, task)) trajectories |= r->has_trajectories;
    if (trajectories)
      md += fmt::format("![{} evaluation paths](trajectories-{}.svg)\n\n", task, task);
  }

  // Across tasks: IQM of the final score, stratified over tasks (scored tasks only).
  std::vector<std::string> scored;
  for (const std::string& task : Tasks(d))
    if (TaskMetric(d, task) == kReportEvalScore) scored.push_back(task);
  if (scored.size() > 1) {
    std::set<std::string> methods;
    for (const std::string& task : scored)
      for (const MethodSummary& m : per_task[task]) methods.insert(m.method);
    std::vector<std::string> ordered(methods.begin(), methods.end());
    std::stable_sort(ordered.begin(), ordered.end(),
                     [](const auto& a, const auto& b) { return MethodRank(a) < MethodRank(b); });
    std::vector<const RunInfo*> runs;
    for (const std::string& task : scored)
      for (const RunInfo* r : RunsOf(d, task)) runs.push_back(r);
    md += "## Across tasks: final normalized score\n\n" + Protocol(runs) + "\n";
    md += "| method | tasks | runs | IQM [95% stratified-bootstrap CI] | mean of task means |\n";
    md += "|---|---|---|---|---|\n";
    for (const std::string& method : ordered) {
      std::vector<std::vector<double>> strata;
      std::vector<double> means;
      size_t count = 0;
      for (const std::string& task : scored)
        if (const MethodSummary* m = FindSummary(per_task[task], method)) {
          strata.push_back(m->final_value.per_seed);
          means.push_back(m->final_value.mean);
          count += m->final_value.per_seed.size();
        }
      const IqmInterval iqm = StratifiedBootstrapIqm(strata, o.bootstrap_samples, 0);
      md += fmt::format("| {} | {} | {} | {:.1f} [{:.1f}, {:.1f}] | {:.1f} |\n", method,
                        strata.size(), count, iqm.iqm, iqm.lo, iqm.hi, Mean(means));
    }
    md += "\n";
  }

  // Every run folder, so a partial set is visible as such.
  md += "## Run folders\n\n" + Protocol([&] {
          std::vector<const RunInfo*> v;
          for (const RunInfo& r : d.runs) v.push_back(&r);
          return v;
        }()) +
        "\n";
  md += "| task | method | seed | env steps | budget | finished | folder |\n";
  md += "|---|---|---|---|---|---|---|\n";
  for (const RunInfo& r : d.runs)
    md += fmt::format("| {} | {} | {} | {} | {} | {} | `{}` |\n", r.task, r.method, r.seed,
                      r.steps_done, r.total_steps > 0 ? std::to_string(r.total_steps) : "?",
                      r.finished ? "yes" : "no", r.dir);
  return md;
}

std::string TimingMarkdown(const ReportData& d, const ReportOptions& o) {
  std::string md = Header(o, "timing");
  md +=
      "- wall time of a run = sum over its evaluation intervals of steps / (env steps/s), so "
      "resumed runs count only the time spent stepping; env steps/s = steps / wall time; "
      "update ms and planner µs per env step are means over the intervals\n\n";
  for (const std::string& task : Tasks(d)) {
    md += fmt::format("## {}\n\n", task) + Protocol(RunsOf(d, task)) + "\n";
    md +=
        "| method | runs | wall per run (mean, min-max) | env steps/s | update ms | planner µs "
        "per env step | planner pretraining |\n|---|---|---|---|---|---|---|\n";
    for (const std::string& method : Methods(d, task)) {
      const auto runs = RunsOf(d, task, method);
      std::vector<double> walls, sps, update, planner;
      std::string pretrain = "—";
      for (const RunInfo* r : runs) {
        walls.push_back(r->wall_s);
        if (r->wall_s > 0) sps.push_back(r->steps_done / r->wall_s);
        const double u = RunMean(d, *r, kReportUpdateMs), p = RunMean(d, *r, kReportPlannerUs);
        if (std::isfinite(u)) update.push_back(u);
        if (std::isfinite(p)) planner.push_back(p);
        if (!r->planner.empty())
          pretrain = fmt::format(
              "{} {} updates, {}", r->planner, r->planner_updates,
              r->pretrain_s >= 0 ? Duration(r->pretrain_s) : std::string("time not recorded"));
      }
      const auto [lo, hi] = std::minmax_element(walls.begin(), walls.end());
      md += fmt::format("| {} | {} | {} ({}-{}) | {} | {} | {} | {} |\n", method, runs.size(),
                        Duration(Mean(walls)), Duration(*lo), Duration(*hi),
                        Number(Mean(sps), "{:.0f}"), Number(Mean(update), "{:.2f}"),
                        Number(Mean(planner), "{:.0f}"), pretrain);
    }
    md += "\n";
  }
  md += "## Per run\n\n| task | method | seed | env steps | wall | env steps/s | folder |\n";
  md += "|---|---|---|---|---|---|---|\n";
  for (const RunInfo& r : d.runs)
    md += fmt::format("| {} | {} | {} | {} | {} | {} | `{}` |\n", r.task, r.method, r.seed,
                      r.steps_done, Duration(r.wall_s),
                      r.wall_s > 0 ? fmt::format("{:.0f}", r.steps_done / r.wall_s) : "—", r.dir);
  return md;
}

std::vector<std::string> WriteReport(const ReportData& d, const ReportOptions& o) {
  if (d.runs.empty()) Fail("no run folder with metric rows to report");
  AFB_CHECK(!o.out_dir.empty(), "report output folder");
  MakeDirs(o.out_dir);
  std::vector<std::string> written;
  auto write = [&](const std::string& name, const std::string& text) {
    const std::string path = o.out_dir + "/" + name;
    WriteFileAtomic(path, text);
    written.push_back(path);
  };
  write("summary.md", SummaryMarkdown(d, o));
  write("timing.md", TimingMarkdown(d, o));
  write("claims.md", ClaimsMarkdown(d, o));
  for (const std::string& task : Tasks(d)) {
    const std::string metric = TaskMetric(d, task);
    std::vector<Curve> curves = Curves(RowsOf(d, task), metric);
    std::stable_sort(curves.begin(), curves.end(), [](const Curve& a, const Curve& b) {
      return MethodRank(a.method) < MethodRank(b.method);
    });
    write(fmt::format("curves-{}.svg", task),
          CurvesSvg(curves, fmt::format("{} ({})", task, ShortProtocol(RunsOf(d, task))),
                    MetricUnit(metric)));
    // Trajectories: per method, the lowest seed that wrote them.
    std::vector<TrajectoryPanel> panels;
    std::string env;
    for (const std::string& method : Methods(d, task))
      for (const RunInfo* r : RunsOf(d, task, method)) {
        if (!r->has_trajectories) continue;
        env = r->env;
        panels.push_back({method, r->seed, ReadTrajectories(r->dir + "/trajectories.csv")});
        break;
      }
    if (!panels.empty() && !env.empty())
      write(fmt::format("trajectories-{}.svg", task),
            TrajectoriesSvg(env, fmt::format("{}: evaluation paths at the end of training", task),
                            panels));
  }
  return written;
}

}  // namespace afb::reports
