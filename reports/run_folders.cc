#include "reports/run_folders.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string_view>
#include <tuple>

#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/error.h"
#include "reports/aggregate.h"
#include "reports/shared_runs.h"

namespace afb::reports {
namespace {

// The machine="..." fields of events.log's start, resume and extend lines.
std::set<std::string> EventMachines(const std::string& dir) {
  std::set<std::string> out;
  std::ifstream in(dir + "/events.log");
  const std::string key = " machine=\"";
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("start ", 0) != 0 && line.rfind("resume ", 0) != 0 &&
        line.rfind("extend ", 0) != 0)
      continue;
    const size_t a = line.find(key);
    if (a == std::string::npos) continue;
    const size_t b = line.find('"', a + key.size());
    if (b != std::string::npos && b > a + key.size())
      out.insert(line.substr(a + key.size(), b - a - key.size()));
  }
  return out;
}

namespace fs = std::filesystem;

double ParseField(const std::string& s) {
  if (s.empty()) return NAN;
  return std::stod(s);
}

}  // namespace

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
    run.train_every = static_cast<int>(num("train_every"));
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
    run.finished = RunFolderFinished(dir, run.total_steps);
    run.machines = EventMachines(dir);
    if (fs::exists(dir + "/pretrain.json")) {
      const auto p = nlohmann::json::parse(ReadFile(dir + "/pretrain.json"), nullptr, false);
      if (!p.is_discarded()) {
        run.planner = p.value("planner", "");
        run.planner_updates = p.value("updates", int64_t{0});
        run.pretrain_s = p.value("wall_s", -1.0);
        run.pretrain_timed_from = p.value("timed_from_update", int64_t{0});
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
  ShareSacRuns(d);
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
    if (!SplitCsvRow(line, &f))
      Fail("{}:{}: a quoted field is not closed, or text follows its closing quote", path, lineno);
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

}  // namespace afb::reports
