// online_speed: wall time of the online loop per method on one task, with the phase breakdown
// the loop logs (env, planner, update, evaluation). For the 500k-step speed figure (AF-Guide on
// halfcheetah-medium, 500k env steps) before the task's real dataset exists: with --synthetic
// the dataset is random-action rollouts of the task's env written to a private $AFBENCH_DATA,
// and the planner is pretrained for a few updates (planning costs the same at any training
// length: the architecture is the task's default).
//
//   online_speed --task halfcheetah-medium --steps 20000 --threads 2 --work /tmp/speed
//       --methods sac,af-guide --synthetic   (one command line)
// prints one Markdown table row per method.
#include <fmt/format.h>
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <sstream>

#include "algos/online/methods.h"
#include "algos/online/online_loop.h"
#include "algos/planners/planner_kinds.h"
#include "core/error.h"
#include "core/malloc_config.h"
#include "datasets/cache.h"
#include "datasets/offline_dataset.h"
#include "datasets/tasks.h"
#include "envs/env.h"
#include "reports/metric_sink.h"

namespace afb {
namespace {

namespace fs = std::filesystem;

// Random-action rollouts of the task's env (1000-step episodes or until terminated).
data::OfflineDataset RandomRollouts(const TaskSpec& task, int64_t size, uint64_t seed) {
  envs::BatchedEnv env(task.env, 1);
  envs::StepBatch b = env.MakeBatch();
  env.Reset(seed, &b);
  const int D = env.spec().obs_dim, A = env.spec().act_dim;
  data::OfflineDataset d;
  d.obs_dim = D;
  d.act_dim = A;
  Rng rng(SeedFor(seed, "actions"));
  Eigen::MatrixXf a(A, 1);
  for (int64_t i = 0; i < size; ++i) {
    for (int k = 0; k < A; ++k) a(k, 0) = float(rng.Uniform(-1, 1));
    d.observations.insert(d.observations.end(), b.obs.data(), b.obs.data() + D);
    env.Step(a, &b);
    d.actions.insert(d.actions.end(), a.data(), a.data() + A);
    d.rewards.push_back(b.reward[0]);
    d.terminals.push_back(b.terminated[0]);
    d.timeouts.push_back(b.truncated[0] || i + 1 == size);
  }
  d.size = size;
  d.metadata[data::kMetaRecipe] = std::string("online_speed random-action rollouts");
  d.metadata[data::kMetaSeed] = int64_t(seed);
  return d;
}

// CPU seconds of this process so far (all threads, user + system).
double CpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double Mean(const std::vector<reports::MetricRow>& rows, const std::string& metric) {
  double s = 0;
  int n = 0;
  for (const auto& r : rows)
    if (r.metric == metric) s += r.value, ++n;
  return n ? s / n : 0.0;
}

int Main(int argc, char** argv) {
  CLI::App app("Online-loop speed per method, with the phase breakdown");
  std::string task_name = "halfcheetah-medium", methods = "sac,af-guide", work = "/tmp/afb-speed";
  int64_t steps = 20000, planner_updates = 20;
  int threads = 1, planner_threads = 1;
  bool synthetic = false;
  app.add_option("--task", task_name)->capture_default_str();
  app.add_option("--methods", methods)->capture_default_str();
  app.add_option("--steps", steps)->capture_default_str();
  app.add_option("--threads", threads)->capture_default_str();
  app.add_option("--planner-threads", planner_threads)->capture_default_str();
  app.add_option("--planner-updates", planner_updates,
                 "Pretraining length of the --synthetic planner")
      ->capture_default_str();
  app.add_option("--work", work, "Folder for runs (and the synthetic data and cache)")
      ->capture_default_str();
  app.add_flag("--synthetic", synthetic, "Random-rollout dataset and a briefly trained planner");
  CLI11_PARSE(app, argc, argv);
  const TaskSpec& task = FindTask(task_name);
  if (synthetic) {
    setenv("AFBENCH_DATA", (work + "/data").c_str(), 1);
    setenv("D4RL_DATASET_DIR", (work + "/data").c_str(), 1);
    setenv("AFBENCH_CACHE", (work + "/cache").c_str(), 1);
    fs::create_directories(work + "/data");
    const std::string file = work + "/data/" + task.d4rl_file;
    if (!fs::exists(file)) data::WriteDataset(file, RandomRollouts(task, 50000, 1));
  }
  fmt::print(
      "| method | threads | planner threads | env steps | wall s | env steps/s | CPU s "
      "| update ms | planner us/step | planner wait us/step | env us/step | eval s (total) "
      "|\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  std::stringstream ss(methods);
  std::string m;
  while (std::getline(ss, m, ',')) {
    const online::MethodSpec& spec = online::FindMethod(m);
    online::OnlineConfig c;
    c.task = task;
    c.method = spec.cli_name;
    c.total_steps = steps;
    c.eval_every = std::min<int64_t>(10000, steps);
    c.checkpoint_every = 0;
    c.threads = threads;
    c.planner_threads = planner_threads;
    c.run_dir = fmt::format("{}/runs/{}-t{}-p{}", work, spec.cli_name, threads, planner_threads);
    c.overwrite = true;
    c.progress = ProgressBar::Mode::kNever;
    if (spec.planner != online::PlannerKind::kNone && synthetic) {
      c.planner_updates = planner_updates;
      const std::string kind = online::PlannerName(spec.planner);
      try {
        planners::PlannerLoadOptions o;
        o.updates = planner_updates;
        planners::LoadCachedPlanner(task, kind, o);
      } catch (const Error&) {
        const std::string file = data::FindDatasetFile(task.name, task.d4rl_file);
        planners::FindPlannerKind(kind).pretrain(
            task, data::ReadActionFreeView(file),
            {.updates = planner_updates, .seed = 0, .threads = threads}, {}, nullptr);
      }
    }
    const double cpu0 = CpuSeconds();
    const online::OnlineResult r = online::RunOnline(c);
    const double cpu = CpuSeconds() - cpu0;
    const auto rows = reports::ReadMetrics(c.run_dir + "/progress.csv");
    double eval_s = 0;
    for (const auto& row : rows)
      if (row.metric == online::kTimeEvalS) eval_s += row.value;
    fmt::print(
        "| {} | {} | {} | {} | {:.1f} | {:.0f} | {:.1f} | {:.2f} | {:.0f} | {:.0f} | {:.1f} | "
        "{:.1f} |\n",
        spec.report_name, threads, planner_threads, r.env_steps, r.wall_s, r.env_steps / r.wall_s,
        cpu, Mean(rows, online::kTimeUpdateMs), Mean(rows, online::kTimePlannerUs),
        Mean(rows, online::kTimePlannerWaitUs), Mean(rows, online::kTimeEnvUs), eval_s);
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace
}  // namespace afb

int main(int argc, char** argv) {
  afb::ConfigureProcess();
  try {
    return afb::Main(argc, argv);
  } catch (const afb::Error& e) {
    fmt::print(stderr, "online_speed: error: {}\n", e.what());
    return 1;
  }
}
