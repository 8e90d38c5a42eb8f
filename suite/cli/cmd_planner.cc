// afbench planner trace: what a pretrained planner proposes on a maze task. Each planner (one per
// --dataset it was trained on) follows two paths from the env's start and plans s~(t+1) at
// every step, as the online loop's planner does (Plan on s_t, then Observe on s_t+1):
//   dataset      a stretch of that planner's own dataset from the start, up to its episode's
//                timeout or --steps rows: the first collection episode that begins within 0.5
//                of the env's reset position and holds a goal row (antmaze); else the row
//                within 0.5 with the longest stretch ahead (maze2d); else the nearest row
//   random walk  the env from its reset state under uniform random actions (--seed)
// Written to --out: planner-trace.csv (trajectories.csv's columns; method = "<label>: <path>")
// and planner-trace.svg (the maze, each path with its targets as dots), and one line per path
// to stdout: the targets' mean xy distance to the state they were planned from and to the next
// state, and the mean guiding reward r_g = -||(s_t+1 - s~(t+1)) / sigma_D|| along the path.
#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "algos/planners/planner_cache.h"
#include "algos/planners/planner_kinds.h"
#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/rng.h"
#include "datasets/action_free_view.h"
#include "datasets/cache.h"
#include "datasets/tasks.h"
#include "envs/env.h"
#include "envs/env_spec.h"
#include "reports/plots.h"
#include "suite/cli/commands.h"

namespace afb::cli {
namespace {

struct TraceArgs {
  std::string task, planner = "afdt", out;
  std::vector<std::string> datasets, labels;
  int64_t updates = 0, checkpoint = 0, steps = 1000;
  uint64_t seed = 0;
  double rtg_target = std::numeric_limits<double>::quiet_NaN();
};

// One path a planner followed: the states s_0..s_T and the targets planned from s_0..s_T-1.
struct TracedPath {
  std::string name;
  std::vector<std::vector<float>> states;
  std::vector<std::vector<float>> targets;
};

// The rows [begin, end) of the collection episode `view` holds that starts at the env's start.
std::pair<int64_t, int64_t> EpisodeFromStart(const data::ActionFreeView& view, float x0, float y0,
                                             int64_t max_rows) {
  const int64_t n = view.size();
  const auto dist = [&](int64_t i) {
    return std::hypot(view.state(i)[0] - x0, view.state(i)[1] - y0);
  };
  const auto episode_end = [&](int64_t i) {  // one past the episode's last row
    while (i < n && !view.timeouts()[i]) ++i;
    return std::min(n, i + 1);
  };
  // an episode that begins at the start and reaches a goal row (antmaze)
  for (int64_t i = 0; i < n; ++i) {
    if ((i == 0 || view.timeouts()[i - 1]) && dist(i) < 0.5) {
      const int64_t end = episode_end(i);
      for (int64_t k = i; k < end; ++k)
        if (view.terminals()[k]) return {i, std::min(end, i + max_rows)};
    }
  }
  // else the row within 0.5 of the start with the longest stretch ahead (up to max_rows) before
  // its episode ends, or the nearest row (maze2d: long episodes, no goal rows)
  int64_t best = 0, best_len = -1, nearest = 0;
  for (int64_t i = 0; i < n; ++i) {
    if (dist(i) < dist(nearest)) nearest = i;
    if (dist(i) >= 0.5 || best_len >= max_rows) continue;
    const int64_t len = std::min(episode_end(i), i + max_rows) - i;
    if (len > best_len) best = i, best_len = len;
  }
  if (best_len < 0) best = nearest;
  return {best, std::min(episode_end(best), best + max_rows)};
}

// Plans along `rows` of the dataset (s_t -> target, then Observe(s_t+1, r_t)).
TracedPath TraceDataset(planners::Planner& planner, const data::ActionFreeView& view,
                        std::pair<int64_t, int64_t> rows) {
  const int D = view.obs_dim();
  TracedPath p;
  p.name = "dataset";
  planner.Allocate(1);
  std::vector<float> goal(D);
  for (int64_t i = rows.first; i < rows.second; ++i) {
    p.states.emplace_back(view.state(i), view.state(i) + D);
    if (i + 1 == rows.second) break;
    planner.Plan(view.state(i), goal.data());
    p.targets.push_back(goal);
    const float r = view.rewards()[i];
    planner.Observe(view.state(i + 1), &r);
  }
  return p;
}

// Plans along a random walk of the env from its reset state.
TracedPath TraceRandomWalk(planners::Planner& planner, const std::string& env_name, uint64_t seed,
                           int64_t steps) {
  envs::BatchedEnv env(env_name, 1);
  envs::StepBatch b = env.MakeBatch();
  env.Reset(seed, &b);
  const int D = env.spec().obs_dim, A = env.spec().act_dim;
  TracedPath p;
  p.name = "random walk";
  planner.Allocate(1);
  Rng rng(seed);
  Eigen::MatrixXf action(A, 1);
  std::vector<float> goal(D);
  p.states.emplace_back(b.obs.col(0).data(), b.obs.col(0).data() + D);
  for (int64_t t = 0; t < steps; ++t) {
    planner.Plan(b.obs.col(0).data(), goal.data());
    p.targets.push_back(goal);
    for (int j = 0; j < A; ++j) action(j, 0) = static_cast<float>(rng.Uniform(-1.0, 1.0));
    env.Step(action, &b);
    planner.Observe(b.final_obs.col(0).data(), &b.reward[0]);
    p.states.emplace_back(b.final_obs.col(0).data(), b.final_obs.col(0).data() + D);
    if (b.terminated[0] || b.truncated[0]) break;
  }
  return p;
}

struct PathStats {
  double from_state = 0, to_next = 0, r_g = 0;  // means over the path's targets
};

PathStats Stats(const TracedPath& p, std::span<const float> sigma) {
  PathStats s;
  const size_t T = p.targets.size();
  for (size_t t = 0; t < T; ++t) {
    const std::vector<float>&g = p.targets[t], &now = p.states[t], &next = p.states[t + 1];
    s.from_state += std::hypot(g[0] - now[0], g[1] - now[1]);
    s.to_next += std::hypot(g[0] - next[0], g[1] - next[1]);
    double sq = 0;
    for (size_t d = 0; d < g.size(); ++d) {
      const double z = (next[d] - g[d]) / sigma[d];
      sq += z * z;
    }
    s.r_g -= std::sqrt(sq);
  }
  if (T > 0) s.from_state /= T, s.to_next /= T, s.r_g /= T;
  return s;
}

void AppendCsv(const std::string& method, const TracedPath& p, std::string* csv,
               std::vector<reports::TrajectoryPoint>* points) {
  for (size_t k = 0; k < p.states.size(); ++k) {
    const bool has = k < p.targets.size();
    const double gx = has ? p.targets[k][0] : NAN, gy = has ? p.targets[k][1] : NAN;
    *csv += fmt::format("{},0,{},{},{},", CsvField(method), k, p.states[k][0], p.states[k][1]);
    *csv += has ? fmt::format("{},{}\n", gx, gy) : std::string(",\n");
    points->push_back({method, 0, static_cast<int64_t>(k), p.states[k][0], p.states[k][1], gx, gy});
  }
}

void RunTrace(const TraceArgs& a) {
  const TaskSpec& task = FindTask(a.task);
  if (task.family != "maze2d" && task.family != "antmaze")
    Fail("planner trace draws maze paths; {} is not a maze task (--task)", task.name);
  if (a.out.empty()) Fail("an output folder is needed (--out)");
  if (!a.labels.empty() && a.labels.size() != std::max<size_t>(1, a.datasets.size()))
    Fail("give one --label per --dataset ({} labels, {} datasets) (--label)", a.labels.size(),
         a.datasets.size());
  const planners::PlannerKind& kind = planners::FindPlannerKind(a.planner);
  CheckRtgTargetPlanner(a.rtg_target, kind.name);
  const int obs_dim = envs::MakeEnvSpec(task.env).obs_dim;
  std::vector<std::string> files = a.datasets;
  if (files.empty()) files.push_back(data::FindDatasetFile(task.name, task.d4rl_file));

  // the env's start: its reset observation under --seed
  envs::BatchedEnv env(task.env, 1);
  envs::StepBatch start = env.MakeBatch();
  env.Reset(a.seed, &start);
  const float x0 = start.obs(0, 0), y0 = start.obs(1, 0);

  std::string csv = std::string("method,episode,step,x,y,goal_x,goal_y\n");
  std::vector<reports::TrajectoryPanel> panels;
  for (size_t f = 0; f < files.size(); ++f) {
    const data::ActionFreeView view = data::ReadActionFreeView(files[f], obs_dim);
    planners::PlannerLoadOptions options;
    options.updates = a.updates;
    options.checkpoint = a.checkpoint;
    options.planner.rtg_target = a.rtg_target;
    planners::PlannerProvenance provenance;
    const std::unique_ptr<planners::Planner> planner = planners::LoadCachedPlanner(
        task, kind.name, view, files[f], !a.datasets.empty(), options, &provenance);
    const int64_t update = provenance.checkpoint_update;
    const std::string label =
        a.labels.empty() ? std::filesystem::path(files[f]).filename().string() : a.labels[f];
    const auto rows = EpisodeFromStart(view, x0, y0, a.steps + 1);
    const std::vector<TracedPath> traced = {
        TraceDataset(*planner, view, rows),
        TraceRandomWalk(*planner, task.env, a.seed, rows.second - rows.first - 1)};
    for (const TracedPath& p : traced) {
      const std::string method = fmt::format("{}: {}", label, p.name);
      const PathStats s = Stats(p, planner->state_std());
      fmt::print(
          "{} ({} checkpoint {}): {} steps{}; target from s_t {:.3f}, to s_t+1 {:.3f} (xy, mean); "
          "r_g {:.3f} (mean)\n",
          method, kind.name, update, p.targets.size(),
          p.name == "dataset" ? fmt::format(" from row {}", rows.first) : std::string(),
          s.from_state, s.to_next, s.r_g);
      reports::TrajectoryPanel panel;
      panel.method = method;
      panel.seed = -1;
      AppendCsv(method, p, &csv, &panel.points);
      panels.push_back(std::move(panel));
    }
  }
  std::filesystem::create_directories(a.out);
  WriteFileAtomic(a.out + "/planner-trace.csv", csv);
  WriteFileAtomic(
      a.out + "/planner-trace.svg",
      reports::TrajectoriesSvg(
          task.env,
          fmt::format("{} planner on {}: targets s̃(t+1) from the start", kind.name, task.name),
          panels,
          "lines: dataset episode from the start / random walk; dots: targets s̃(t+1); ring: "
          "start; star: goal"));
  fmt::print("wrote {0}/planner-trace.csv and {0}/planner-trace.svg\n", a.out);
}

}  // namespace

void AddPlannerCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("planner", "Look at what a pretrained planner proposes");
  cmd->require_subcommand(1);
  CLI::App* trace = cmd->add_subcommand(
      "trace",
      "Maze tasks: the planner's targets along a dataset episode from the start and along a "
      "random walk, as a CSV, a maze picture and mean distances");
  auto a = std::make_shared<TraceArgs>();
  trace->add_option("--task", a->task, "Maze task")->required();
  trace->add_option("--planner", a->planner, "afdt | imi | tt")->capture_default_str();
  trace->add_option("--dataset", a->datasets,
                    "Dataset file the planner was trained on; repeat it for planners side by "
                    "side (default: the task's file in the cache)");
  trace->add_option("--label", a->labels, "A name per --dataset (default: the file's name)");
  trace->add_option("--updates", a->updates, "The planner's training length (default 50000)")
      ->check(IntRange(1, 100000000));
  trace
      ->add_option("--checkpoint", a->checkpoint,
                   "The planner checkpoint's update (default: lowest validation loss)")
      ->check(IntRange(1, 100000000));
  trace->add_option("--steps", a->steps, "Steps per path at most")
      ->check(IntRange(1, 100000))
      ->capture_default_str();
  trace->add_option("--seed", a->seed, "The env's reset and the random walk's actions")
      ->capture_default_str();
  trace
      ->add_option("--rtg-target", a->rtg_target,
                   "AFDT: the return-to-go the paths start from, unscaled (default: the task's, "
                   "the paper's)")
      ->check(FiniteNumber());
  trace->add_option("--out", a->out, "Output folder")->required();
  trace->callback([a] { RunTrace(*a); });
  AddPlannerEvalCommand(cmd);
}

}  // namespace afb::cli
