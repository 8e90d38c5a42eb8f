#include "suite/sweep/local.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "core/atomic_file.h"
#include "core/error.h"
#include "suite/runner.h"
#include "suite/sweep/util.h"

namespace afb::sweep {

void RunLocal(const Manifest& m, const std::string& dir, const std::vector<int>& cells,
              const std::vector<int>& pretrain, const SubmitOptions& o) {
  const std::string self = runner::SelfPath();
  const int cores = Cores();
  const int jobs =
      std::max(1, o.jobs > 0 ? o.jobs : std::min(cores, static_cast<int>(cells.size())));
  const int threads = o.threads > 0 ? o.threads : std::max(1, cores / jobs);
  const int pretrain_threads = o.threads > 0 ? o.threads : cores;
  std::vector<std::string> plan;
  for (int j : pretrain)
    plan.push_back(fmt::format(
        "pretrain {} {}: {}", m.pretrain[j].task, m.pretrain[j].planner,
        runner::CommandLine({self, "sweep", "pretrain", dir, "--index", std::to_string(j),
                             "--threads", std::to_string(pretrain_threads)})));
  plan.push_back(
      fmt::format("cells {}, {} at a time x {} thread(s): afbench sweep cell {} "
                  "--index <i> --threads {}",
                  Ranges(cells), jobs, threads, dir, threads));
  plan.push_back("report: " + runner::CommandLine(ReportArgv(m, dir, self)));
  if (o.dry_run) {
    std::string text;
    for (const std::string& l : plan) text += l + "\n";
    WriteFileAtomic(dir + "/local-plan.txt", text);
    fmt::print("local plan (--dry-run: nothing runs; also in {}/local-plan.txt):\n", dir);
    for (const std::string& l : plan) fmt::print("  {}\n", l);
    return;
  }

  // pretraining first, one job at a time over every core
  for (size_t k = 0; k < pretrain.size(); ++k) {
    const int j = pretrain[k];
    fmt::print("{}\n", plan[k]);
    std::fflush(stdout);
    std::string error;
    int stop = 0;  // a stop goes on to the job, which keeps its training state
    const int code =
        runner::RunForwarding({self, "sweep", "pretrain", dir, "--index", std::to_string(j),
                               "--threads", std::to_string(pretrain_threads)},
                              /*capture_stderr=*/true, &error, nullptr, &stop);
    if (code == kExitInterrupted || (stop != 0 && code == 0))
      throw Interrupted(fmt::format(
          "pretraining job {} ({} {}) stopped; no cell ran (`afbench sweep resubmit {}` "
          "continues from its kept training state)",
          j, m.pretrain[j].task, m.pretrain[j].planner, dir));
    if (code != 0)
      Fail(
          "pretraining job {} ({} {}) failed: {}; no cell ran (`afbench sweep resubmit {}` "
          "tries again)",
          j, m.pretrain[j].task, m.pretrain[j].planner,
          error.empty() ? fmt::format("exit {}", code) : error, dir);
  }

  // the cells, `jobs` at a time; each an `afbench sweep cell` child logging to logs/
  std::vector<runner::Cell> pool;
  for (int i : cells) {
    runner::Cell c;
    c.spec = Spec(m, dir, i);
    c.label = fmt::format("{} {}", m.cells[i].task, c.spec.method->report_name);
    c.log = fmt::format("{}/logs/cell-{}.out", dir, i);
    c.state = runner::Cell::State::kWaiting;
    pool.push_back(std::move(c));
  }
  MakeDirs(dir + "/logs");
  runner::Display display(runner::ParseProgressMode(o.progress), "sweep " + m.name);
  auto launch = [&](runner::Cell& c) {
    const int i = cells[&c - pool.data()];
    const int fd = ::open(c.log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) Fail("cannot write {}: {}", c.log, std::strerror(errno));
    const pid_t pid = runner::Spawn({self, "sweep", "cell", dir, "--index", std::to_string(i),
                                     "--threads", std::to_string(threads)},
                                    fd, fd, /*own_group=*/true);
    ::close(fd);
    return pid;
  };
  int stopped = 0;
  if (!runner::RunCellPool(pool, jobs, display, launch, &stopped)) {
    fmt::print(
        "stopped: {} running cell(s) stopped at their last checkpoint; `afbench sweep "
        "resubmit {}` continues where they left off\n",
        stopped, dir);
    std::fflush(stdout);
    std::exit(130);
  }
  WriteSweepReport(m, dir);
  for (size_t k = 0; k < pool.size(); ++k)
    if (pool[k].state == runner::Cell::State::kFailed) {
      int failed = 0;
      for (const runner::Cell& c : pool) failed += c.state == runner::Cell::State::kFailed;
      Fail("{} of {} cells failed; first: {} (rerun it alone: afbench sweep cell {} --index {})",
           failed, pool.size(), pool[k].error, dir, cells[k]);
    }
}

}  // namespace afb::sweep
