// `afbench sweep` as a user runs it: the local backend end to end (report over both cells,
// --cells, status, resubmit, finished cells kept), the Slurm scripts of a --dry-run (no sbatch
// needed), and bad input (one error line, non-zero exit, nothing finished lost).
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "core/atomic_file.h"
#include "tests/run_command.h"
#include "tests/suite/run_sandbox.h"

namespace {

namespace fs = std::filesystem;
using Result = afb::testing_util::CommandResult;
using afb::testing_util::Sandbox;

using afb::testing_util::Has;
using afb::testing_util::OneLine;

int Count(const std::string& text, const std::string& part) {
  int n = 0;
  for (size_t at = text.find(part); at != std::string::npos; at = text.find(part, at + 1)) ++n;
  return n;
}

void WriteExecutable(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
  fs::permissions(path, fs::perms::owner_all | fs::perms::group_read | fs::perms::others_read);
}

// A smoke sweep of AF-Guide on a small maze2d-umaze dataset, written (--dry-run) into
// <box>/runs/<name>; returns its folder and the sweep command that runs it.
std::pair<std::string, std::string> SmallGuidedSweep(const Sandbox& box, const std::string& name) {
  Result r = box.Cli("dataset make --task maze2d-umaze --size 20000 --num-envs 4");
  EXPECT_EQ(r.code, 0) << r.out;
  const std::string dir = box.Out() + "/" + name;
  const std::string sweep =
      "sweep --backend local --tasks maze2d-umaze --methods af-guide --seeds 0 --preset smoke "
      "--steps 1000 --progress never --out " +
      dir;
  r = box.Cli(sweep + " --dry-run");
  EXPECT_EQ(r.code, 0) << r.out;
  return {dir, sweep};
}

// Two SAC cells (maze2d-umaze needs no dataset for SAC) of 1000 steps.
constexpr const char* kSweep =
    "sweep --backend local --tasks maze2d-umaze --methods sac --seeds 0-1 --preset smoke "
    "--steps 1000 --progress never --out ";

TEST(SweepTest, LocalBackendRunsCellsKeepsFinishedOnesAndReports) {
  const Sandbox box("sweep_local");
  const std::string dir = box.Out() + "/sweep";

  // --cells 0: only the first cell runs
  Result r = box.Cli(kSweep + dir + " --cells 0");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "2 cells (1 task x 1 method x 2 seeds)")) << r.out;
  EXPECT_TRUE(Has(r.out, "finished maze2d-umaze SAC seed 0")) << r.out;
  EXPECT_FALSE(Has(r.out, "seed 1")) << r.out;
  const nlohmann::json manifest = nlohmann::json::parse(afb::ReadFile(dir + "/sweep.json"));
  EXPECT_EQ(manifest["afbench_version"], AFB_VERSION);
  EXPECT_EQ(manifest["preset"], "smoke");
  ASSERT_EQ(manifest["cells"].size(), 2u);
  EXPECT_EQ(manifest["cells"][1]["dir"], "maze2d-umaze/sac/seed-1");
  EXPECT_EQ(manifest["cells"][1]["pretrain"], -1);
  EXPECT_TRUE(manifest["pretrain"].empty());
  EXPECT_EQ(nlohmann::json::parse(afb::ReadFile(dir + "/state/cell-0.json"))["state"], "done");

  // status: one done, one pending; a running state whose process is gone is interrupted
  r = box.Cli("sweep status " + dir);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "2 cells: 1 done, 0 running, 0 interrupted, 0 failed, 1 pending"))
      << r.out;
  nlohmann::json gone = {{"state", "running"}, {"host", ""}, {"pid", 1 << 30}, {"job_id", ""}};
  char host[256] = {};
  gethostname(host, sizeof(host) - 1);
  gone["host"] = std::string(host).substr(0, std::string(host).find('.'));
  afb::WriteFileAtomic(dir + "/state/cell-1.json", gone.dump());
  r = box.Cli("sweep status " + dir);
  EXPECT_TRUE(Has(r.out, "1 interrupted")) << r.out;
  EXPECT_TRUE(Has(r.out, "gone")) << r.out;

  // resubmit: cell 0 kept, cell 1 runs; the report covers both
  const auto before = fs::last_write_time(dir + "/maze2d-umaze/sac/seed-0/progress.csv");
  r = box.Cli("sweep resubmit " + dir + " --progress never");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "1 done (kept), 0 running, 1 to run")) << r.out;
  EXPECT_TRUE(Has(r.out, "finished maze2d-umaze SAC seed 1")) << r.out;
  EXPECT_FALSE(Has(r.out, "seed 0")) << r.out;
  EXPECT_EQ(fs::last_write_time(dir + "/maze2d-umaze/sac/seed-0/progress.csv"), before);
  const std::string md = afb::ReadFile(dir + "/report/summary.md");
  EXPECT_TRUE(Has(md, "| SAC | 2 (0, 1) | 1000 |")) << md;
  EXPECT_EQ(Count(md, "| maze2d-umaze | SAC | "), 2) << md;
  r = box.Cli("sweep status " + dir);
  EXPECT_TRUE(Has(r.out, "2 cells: 2 done")) << r.out;
  EXPECT_TRUE(Has(r.out, "1000/1000")) << r.out;

  // the same command again runs nothing; a cell run alone is skipped when complete
  r = box.Cli(kSweep + dir);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "2 done (kept), 0 running, 0 to run")) << r.out;
  EXPECT_FALSE(Has(r.out, "started")) << r.out;
  r = box.Cli("sweep cell " + dir + " --index 1");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "already complete (1000 env steps), skipped")) << r.out;
  EXPECT_EQ(fs::last_write_time(dir + "/maze2d-umaze/sac/seed-0/progress.csv"), before);

  // the sweep as a clean clone has it (collected files only: no state, no checkpoints) is done
  fs::remove_all(dir + "/state");
  for (const char* cell : {"seed-0", "seed-1"})
    fs::remove_all(dir + "/maze2d-umaze/sac/" + std::string(cell) + "/checkpoint");
  r = box.Cli(kSweep + dir);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "2 done (kept), 0 running, 0 to run")) << r.out;
  EXPECT_FALSE(Has(r.out, "started")) << r.out;
  EXPECT_EQ(fs::last_write_time(dir + "/maze2d-umaze/sac/seed-0/progress.csv"), before);

  // a dry run prints the local plan and runs nothing
  r = box.Cli(kSweep + box.Out() + "/plan --dry-run");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "local plan (--dry-run")) << r.out;
  EXPECT_TRUE(Has(r.out, "sweep cell " + box.Out() + "/plan --index <i>")) << r.out;
  EXPECT_FALSE(fs::exists(box.Out() + "/plan/maze2d-umaze")) << r.out;

  // --threads sets each cell's threads (default: cores / jobs); 0 or less is refused
  r = box.Cli(kSweep + box.Out() + "/plan --dry-run --jobs 2 --threads 1");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "2 at a time x 1 thread(s)")) << r.out;
  EXPECT_TRUE(Has(r.out, "--index <i> --threads 1")) << r.out;
  r = box.Cli(kSweep + box.Out() + "/plan --dry-run --threads -1");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(Has(r.out, "afbench: error: --threads must be 1 or more (got -1)")) << r.out;
}

// Guided methods: one pretraining job per (task, planner kind) runs before the cells, its
// record reaches each cell's folder (timing.md reads it).
TEST(SweepTest, LocalBackendPretrainsOncePerTaskAndPlannerKind) {
  const Sandbox box("sweep_pretrain");
  Result r = box.Cli("dataset make --task maze2d-umaze --size 20000 --num-envs 4");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string dir = box.Out() + "/guided";
  r = box.Cli(
      "sweep --backend local --tasks maze2d-umaze --methods af-guide,af-guide-sac "
      "--seeds 0 --preset smoke --steps 1000 --progress never --out " +
      dir);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "2 to run after 1 pretraining job(s)")) << r.out;
  EXPECT_EQ(Count(r.out, "pretrain maze2d-umaze afdt: afbench sweep pretrain"), 1) << r.out;
  EXPECT_TRUE(Has(r.out, "finished maze2d-umaze AF-Guide[SAC] seed 0")) << r.out;
  const nlohmann::json m = nlohmann::json::parse(afb::ReadFile(dir + "/sweep.json"));
  ASSERT_EQ(m["pretrain"].size(), 1u);
  EXPECT_EQ(m["cells"][0]["pretrain"], 0);
  EXPECT_EQ(m["cells"][1]["pretrain"], 0);
  EXPECT_TRUE(fs::exists(dir + "/maze2d-umaze/pretrain-afdt.json"));
  EXPECT_TRUE(fs::exists(dir + "/maze2d-umaze/af-guide/seed-0/pretrain.json"));
  EXPECT_EQ(nlohmann::json::parse(afb::ReadFile(dir + "/state/pretrain-0.json"))["state"], "done");
  const std::string timing = afb::ReadFile(dir + "/report/timing.md");
  EXPECT_TRUE(Has(timing, "afdt 200 updates")) << timing;
  // the job again, on other threads, finds the planner cached and keeps the record of the
  // run that trained it: its command and its time
  const nlohmann::json trained =
      nlohmann::json::parse(afb::ReadFile(dir + "/maze2d-umaze/pretrain-afdt.json"));
  ASSERT_GT(trained["wall_s"].get<double>(), 0) << trained.dump();
  r = box.Cli("sweep pretrain " + dir + " --index 0 --threads 3");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "afdt planner already cached")) << r.out;
  EXPECT_EQ(nlohmann::json::parse(afb::ReadFile(dir + "/maze2d-umaze/pretrain-afdt.json")),
            trained);
}

TEST(SweepTest, SlurmDryRunWritesTheArrayScriptsWithoutSbatch) {
  const Sandbox box("sweep_dry");
  const std::string dir = box.Out() + "/slurm";
  const Result r = box.Cli(
      "sweep --backend slurm --dry-run --tasks maze2d-medium,maze2d-large --methods sac,af-guide "
      "--seeds 0-1 --preset smoke --cpus-per-task 2 --time 00:10:00 --partition p1 --mem 2G "
      "--name ci --out " +
      dir);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "8 cells (2 tasks x 2 methods x 2 seeds)")) << r.out;
  EXPECT_TRUE(Has(r.out, "8 to run after 2 pretraining job(s)")) << r.out;
  // the dependencies: cells after the pretraining (afterok), the report after the cells
  EXPECT_TRUE(Has(r.out, "sbatch --parsable " + dir + "/slurm/pretrain.sbatch")) << r.out;
  EXPECT_TRUE(Has(r.out,
                  "sbatch --parsable --dependency=afterok:<pretrain job> "
                  "--kill-on-invalid-dep=yes " +
                      dir + "/slurm/cells.sbatch"))
      << r.out;
  EXPECT_TRUE(Has(
      r.out, "sbatch --parsable --dependency=afterany:<cells job> " + dir + "/slurm/report.sbatch"))
      << r.out;
  const std::string cells = afb::ReadFile(dir + "/slurm/cells.sbatch");
  for (const std::string& s :
       {std::string("#SBATCH --array=0-7\n"), std::string("#SBATCH --job-name=afb-cells-ci\n"),
        std::string("#SBATCH --cpus-per-task=2\n"), std::string("#SBATCH --time=00:10:00\n"),
        std::string("#SBATCH --partition=p1\n"), std::string("#SBATCH --mem=2G\n"),
        std::string("#SBATCH --requeue\n"), "#SBATCH --output=" + dir + "/logs/cell-%a.out\n",
        "sweep cell " + dir + " --index \"$SLURM_ARRAY_TASK_ID\"\n"})
    EXPECT_TRUE(Has(cells, s)) << s << "\n" << cells;
  const std::string pretrain = afb::ReadFile(dir + "/slurm/pretrain.sbatch");
  EXPECT_TRUE(Has(pretrain, "#SBATCH --array=0-1\n")) << pretrain;
  EXPECT_TRUE(Has(pretrain, "sweep pretrain " + dir + " --index \"$SLURM_ARRAY_TASK_ID\"\n"))
      << pretrain;
  const std::string report = afb::ReadFile(dir + "/slurm/report.sbatch");
  EXPECT_TRUE(Has(report, " report " + dir + " --out " + dir + "/report")) << report;
  EXPECT_FALSE(Has(report, "--array")) << report;
  EXPECT_FALSE(fs::exists(dir + "/slurm/jobs.json")) << "a dry run submits nothing";
  // the manifest: AF-Guide cells need their task's AFDT job, SAC cells none
  const nlohmann::json m = nlohmann::json::parse(afb::ReadFile(dir + "/sweep.json"));
  ASSERT_EQ(m["cells"].size(), 8u);
  ASSERT_EQ(m["pretrain"].size(), 2u);
  EXPECT_EQ(m["pretrain"][1]["task"], "maze2d-large");
  EXPECT_EQ(m["pretrain"][1]["planner"], "afdt");
  EXPECT_EQ(m["cells"][0]["method"], "sac");
  EXPECT_EQ(m["cells"][0]["pretrain"], -1);
  EXPECT_EQ(m["cells"][5]["dir"], "maze2d-large/af-guide/seed-0");
  EXPECT_EQ(m["cells"][5]["pretrain"], 1);
  EXPECT_EQ(m["cells"][5]["total_steps"], 2000);

  // a failed cell rerun alone: --cells 5 -> an array of one
  const Result one = box.Cli("sweep resubmit " + dir + " --dry-run --cells 5");
  ASSERT_EQ(one.code, 0) << one.out;
  EXPECT_TRUE(Has(afb::ReadFile(dir + "/slurm/cells.sbatch"), "#SBATCH --array=5\n"));
  EXPECT_TRUE(Has(afb::ReadFile(dir + "/slurm/pretrain.sbatch"), "#SBATCH --array=1\n"));
}

// AF-Guide[TT]'s search: the preset's with the --tt-* flags over it, recorded in sweep.json and
// in the command; every cell (a Slurm array task runs `sweep cell DIR --index i`) writes all of
// it into the config.json its train child runs; another search for the same folder is refused.
TEST(SweepTest, TtSearchIsRecordedAndReachesEveryCell) {
  const Sandbox box("sweep_tt");
  const std::string dir = box.Out() + "/tt";
  const std::string sweep =
      "sweep --backend slurm --dry-run --tasks maze2d-umaze --methods af-guide,af-guide-tt "
      "--seeds 0 --preset smoke --out " +
      dir;
  Result r = box.Cli(sweep + " --tt-beam 8 --tt-context -1");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out,
                  "AF-Guide[TT] search: beam 8 x 1, horizon 2, context max, replan every "
                  "2, top-k 10, fp16 weights\n"))
      << r.out;
  const nlohmann::json m = nlohmann::json::parse(afb::ReadFile(dir + "/sweep.json"));
  EXPECT_EQ(m["tt_search"], nlohmann::json::parse(R"({"beam_width": 8, "expansion": 1,
      "horizon": 2, "context_transitions": -1, "replan_every": 2, "top_k_state": 10,
      "weight_bits": 16})"))
      << m.dump(2);
  EXPECT_TRUE(Has(m["command"].get<std::string>(), "--preset smoke --tt-beam 8 --tt-context -1"))
      << m["command"];
  ASSERT_EQ(m["cells"][1]["method"], "af-guide-tt");

  // the cell as an array task runs it: its config.json (the run its train child reads back)
  // holds the search (here the child stops at the missing dataset)
  r = box.Cli("sweep cell " + dir + " --index 1");
  EXPECT_EQ(r.code, 1) << r.out;
  const std::string run = dir + "/maze2d-umaze/af-guide-tt/seed-0";
  EXPECT_TRUE(Has(afb::ReadFile(run + "/train.log"), "train --run-dir " + run + " --threads"));
  EXPECT_EQ(nlohmann::json::parse(afb::ReadFile(run + "/config.json"))["tt_search"],
            m["tt_search"]);

  // the same folder with another search: refused, one line
  r = box.Cli(sweep + " --tt-beam 4");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(Has(r.out,
                  "holds a sweep of other cells (AF-Guide[TT] search beam 8 x 1, horizon 2, "
                  "context max, replan every 2, top-k 10, fp16 weights there, beam 4 x 1"))
      << r.out;
  EXPECT_TRUE(OneLine(r.out)) << r.out;

  // bad or unused flags: one line, nothing written
  const std::string other = " --out " + box.Out() + "/other";
  for (const auto& [args, expect] : std::vector<std::pair<std::string, std::string>>{
           {"--methods af-guide-tt --tt-expansion 0",
            "expansion 0 is out of range: 1 or more (--tt-expansion)"},
           {"--methods af-guide-tt --tt-top-k 101",
            "top-k 101 is out of range: 1 to the maze2d-umaze tt planner's model's 100 bins"},
           {"--methods af-guide-tt --tt-context 8",
            "context 8 + horizon 2 + 1 = 11 transitions do not fit the maze2d-umaze tt planner's "
            "model's window of 10"},
           {"--methods sac,af-guide --tt-top-k 3", "af-guide-tt is not among the methods"}}) {
    r = box.Cli("sweep --tasks maze2d-umaze --preset smoke " + args + other);
    EXPECT_EQ(r.code, 1) << args << "\n" << r.out;
    EXPECT_TRUE(Has(r.out, expect)) << args << "\n" << r.out;
    EXPECT_TRUE(OneLine(r.out)) << args << "\n" << r.out;
  }
  EXPECT_FALSE(fs::exists(box.Out() + "/other"));
}

// --set key=value: a train setting over the preset's reaches every cell's config.json, is recorded
// in sweep.json and its command, and is part of what makes a sweep the same sweep.
TEST(SweepTest, TrainSettingsReachEveryCell) {
  const Sandbox box("sweep_set");
  const std::string dir = box.Out() + "/set";
  const std::string sweep =
      "sweep --backend local --tasks maze2d-umaze --methods sac --seeds 0-1 --preset smoke "
      "--steps 400 --progress never --jobs 2 --out " +
      dir;
  Result r = box.Cli(sweep + " --set train-every=1 --set batch-size=64");
  ASSERT_EQ(r.code, 0) << r.out;
  for (int seed : {0, 1}) {
    const nlohmann::json c = nlohmann::json::parse(
        afb::ReadFile(dir + "/maze2d-umaze/sac/seed-" + std::to_string(seed) + "/config.json"));
    EXPECT_EQ(c["train_every"], 1) << c.dump(2);
    EXPECT_EQ(c["batch_size"], 64) << c.dump(2);
  }
  const nlohmann::json m = nlohmann::json::parse(afb::ReadFile(dir + "/sweep.json"));
  EXPECT_EQ(m["set"], nlohmann::json::parse(R"({"train-every": "1", "batch-size": "64"})"));
  EXPECT_TRUE(Has(m["command"].get<std::string>(), "--set train-every=1 --set batch-size=64"))
      << m["command"];
  // the same sweep again: nothing to do; other settings: refused, one line
  r = box.Cli(sweep + " --set train-every=1 --set batch-size=64");
  EXPECT_EQ(r.code, 0) << r.out;
  r = box.Cli(sweep + " --set train-every=2");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(Has(r.out,
                  "train settings train-every=1 batch-size=64 there, train-every=2 asked "
                  "for"))
      << r.out;
  EXPECT_TRUE(OneLine(r.out)) << r.out;
  // keys the preset or the sweep own, unknown keys, bad values: one line, nothing written
  const std::string other = " --out " + box.Out() + "/other";
  for (const auto& [set, expect] : std::vector<std::pair<std::string, std::string>>{
           {"steps=5", "--set steps: not a train setting a sweep can set"},
           {"eval-every=10", "--set eval-every: not a train setting"},
           {"batch-size=0", "batch-size must be a whole number from 1 to 1000000"},
           {"beta=nan", "beta must be a finite number"},
           {"init=xavier", "init must be torch or orthogonal"},
           {"train-every", "expected key=value"}}) {
    r = box.Cli("sweep --tasks maze2d-umaze --methods sac --preset smoke --dry-run --set " + set +
                other);
    EXPECT_EQ(r.code, 1) << set << "\n" << r.out;
    EXPECT_TRUE(Has(r.out, expect)) << set << "\n" << r.out;
    EXPECT_TRUE(OneLine(r.out)) << set << "\n" << r.out;
  }
  EXPECT_FALSE(fs::exists(box.Out() + "/other"));
}

// SIGTERM to a running cell (scancel, a local stop): its run checkpoints the current step and
// exits 3, the cell is recorded as interrupted and exits 3 too, and the next `sweep cell` resumes
// it to the end.
TEST(SweepTest, StoppedCellIsInterruptedAndResumes) {
  const Sandbox box("sweep_stop");
  const std::string dir = box.Out() + "/stop";
  Result r = box.Cli(
      "sweep --backend local --dry-run --tasks maze2d-umaze --methods sac --seeds 0 "
      "--preset smoke --steps 4000 --out " +
      dir);
  ASSERT_EQ(r.code, 0) << r.out;
  // once the run has a row, its `afbench train` child is frozen, the cell gets SIGTERM and
  // passes it on, and the child is let go: it stops partway however fast the machine trains
  const std::string run = dir + "/maze2d-umaze/sac/seed-0";
  const fs::path script = box.root / "stop.sh";
  WriteExecutable(script, box.Env() + AFB_BINARY + " sweep cell " + dir +
                              " --index 0 --threads 1 > " + (box.root / "cell.log").string() +
                              " 2>&1 &\n"
                              "pid=$!\n"
                              "for i in $(seq 12000); do\n"
                              "  [ \"$(wc -l < " +
                              run +
                              "/progress.csv 2>/dev/null)\" -ge 2 ] 2>/dev/null && break\n"
                              "  sleep 0.01\n"
                              "done\n"
                              "child=$(awk -v p=$pid '$4 == p { print $1 }' /proc/[0-9]*/stat "
                              "2>/dev/null)\n"
                              "kill -STOP $child\n"
                              "kill -TERM $pid\n"
                              "sleep 0.5\n"
                              "kill -CONT $child\n"
                              "wait $pid\n"
                              "echo \"exit $?\"\n");
  r = afb::testing_util::RunCommand("sh " + script.string());
  EXPECT_TRUE(Has(r.out, "exit 3")) << r.out << afb::ReadFile((box.root / "cell.log").string());
  const nlohmann::json st = nlohmann::json::parse(afb::ReadFile(dir + "/state/cell-0.json"));
  EXPECT_EQ(st["state"], "interrupted") << st.dump(2);
  const std::string events = afb::ReadFile(run + "/events.log");
  EXPECT_TRUE(Has(events, "interrupted step=")) << events;
  const int64_t at = std::stoll(afb::ReadFile(run + "/checkpoint/LATEST"));
  EXPECT_GT(at, 0);
  EXPECT_LT(at, 4000);
  r = box.Cli("sweep cell " + dir + " --index 0 --threads 2");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "resuming at step " + std::to_string(at))) << r.out;
  EXPECT_EQ(nlohmann::json::parse(afb::ReadFile(dir + "/state/cell-0.json"))["state"], "done");
}

// SIGTERM to a running pretraining job: it goes on to the `afbench pretrain` child, which saves
// its training state and exits 3; the job is recorded as interrupted and exits 3 too, and
// running the sweep again resumes the pretraining at the update it stopped and finishes.
TEST(SweepTest, StoppedPretrainingIsInterruptedAndResumes) {
  const Sandbox box("sweep_pretrain_stop");
  const auto [dir, sweep] = SmallGuidedSweep(box, "stop");
  ASSERT_FALSE(::testing::Test::HasFailure());
  Result r;
  // the job in the background. Once its `afbench pretrain` child says it trains, the child is
  // frozen (SIGSTOP), the job gets SIGTERM and passes it on, and the child is let go (SIGCONT):
  // it meets the signal after its next update however fast the machine trains.
  const std::string log = (box.root / "pretrain.log").string();
  const fs::path script = box.root / "stop.sh";
  WriteExecutable(script, box.Env() + AFB_BINARY + " sweep pretrain " + dir +
                              " --index 0 --threads 1 > " + log + " 2>&1 &\n" +
                              "pid=$!\n"
                              "for i in $(seq 6000); do\n"
                              "  grep -q 'pretraining afdt on' " +
                              log +
                              " && break\n"
                              "  sleep 0.01\n"
                              "done\n"
                              // the child: the process whose parent is the job (/proc/PID/stat's
                              // fourth field), found without procps
                              "child=$(awk -v p=$pid '$4 == p { print $1 }' /proc/[0-9]*/stat "
                              "2>/dev/null)\n"
                              "kill -STOP $child\n"
                              "kill -TERM $pid\n"
                              "sleep 0.5\n"  // the job passes stops on within 0.2 s
                              "kill -CONT $child\n"
                              "wait $pid\n"
                              "echo \"exit $?\"\n");
  r = afb::testing_util::RunCommand("sh " + script.string());
  const std::string job = afb::ReadFile(log);
  EXPECT_TRUE(Has(r.out, "exit 3")) << r.out << job;
  const nlohmann::json st = nlohmann::json::parse(afb::ReadFile(dir + "/state/pretrain-0.json"));
  EXPECT_EQ(st["state"], "interrupted") << st.dump(2);
  EXPECT_TRUE(Has(st.value("why", ""), "pretraining the afdt planner for maze2d-umaze stopped"))
      << st.dump(2);
  const std::string prefix = "afbench: interrupted: stopped by signal 15 at update ";
  const size_t at_pos = job.find(prefix);
  ASSERT_NE(at_pos, std::string::npos) << job;
  const int64_t at = std::stoll(job.substr(at_pos + prefix.size()));
  EXPECT_GT(at, 0) << job;
  EXPECT_LT(at, 200) << job;
  std::vector<fs::path> states;
  for (const auto& e : fs::directory_iterator(box.root / "cache" / "planners"))
    if (e.path().extension() == ".state") states.push_back(e.path());
  ASSERT_EQ(states.size(), 1u);
  // the job's state names the planner file, so status needs no dataset to say how far it is
  const fs::path planner_file = states[0].parent_path() / states[0].stem();
  EXPECT_EQ(st.value("planner_file", ""), planner_file.string()) << st.dump(2);
  const fs::path data = box.root / "data", away = box.root / "data-away";
  fs::rename(data, away);
  // status lists the pretraining job beside the cells
  r = box.Cli("sweep status " + dir);
  fs::rename(away, data);
  EXPECT_EQ(r.code, 0) << r.out;
  // with the update its kept training state is at
  EXPECT_TRUE(
      Has(r.out, fmt::format("maze2d-umaze           afdt           interrupted  state saved "
                             "at update {} of 200; pretraining the afdt",
                             at)))
      << r.out;
  EXPECT_TRUE(
      Has(r.out, "1 pretraining job(s): 0 done, 0 running, 1 interrupted, 0 failed, 0 pending"))
      << r.out;
  EXPECT_TRUE(Has(r.out, "1 cells: 0 done, 0 running, 0 interrupted, 0 failed, 1 pending"))
      << r.out;

  r = box.Cli(sweep);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(Has(r.out, "resuming afdt pretraining of maze2d-umaze at update " +
                             std::to_string(at) + " (" + states[0].string() + ")"))
      << r.out;
  EXPECT_EQ(nlohmann::json::parse(afb::ReadFile(dir + "/state/pretrain-0.json"))["state"], "done");
  EXPECT_FALSE(fs::exists(states[0]));
  EXPECT_TRUE(fs::exists(planner_file));
  EXPECT_TRUE(Has(r.out, "finished maze2d-umaze AF-Guide seed 0")) << r.out;
  r = box.Cli("sweep status " + dir);
  EXPECT_TRUE(Has(r.out, "1 pretraining job(s): 1 done")) << r.out;
  EXPECT_TRUE(Has(r.out, "1 cells: 1 done")) << r.out;
  // the record says its time covers the updates after the resume only, and the report too
  const nlohmann::json rec =
      nlohmann::json::parse(afb::ReadFile(dir + "/maze2d-umaze/pretrain-afdt.json"));
  EXPECT_EQ(rec["timed_from_update"], at) << rec.dump(2);
  const std::string timing = afb::ReadFile(dir + "/report/timing.md");
  EXPECT_TRUE(Has(timing, fmt::format("for updates {}-200 (it resumed a stopped pretraining)", at)))
      << timing;
}

// A job stopped while its `afbench pretrain` child waits for another process's planner lock
// (before any training, so there is no state to keep) is interrupted, not failed.
TEST(SweepTest, PretrainingStoppedBeforeItsTrainingIsInterrupted) {
  const Sandbox box("sweep_pretrain_wait_stop");
  const std::string dir = SmallGuidedSweep(box, "wait").first;
  ASSERT_FALSE(::testing::Test::HasFailure());
  // the planner's path, from the error that says it is not cached
  Result r = box.Cli("planner eval --task maze2d-umaze --updates 200");
  ASSERT_NE(r.code, 0) << r.out;
  const size_t open = r.out.find("in the cache (");
  ASSERT_NE(open, std::string::npos) << r.out;
  const size_t from = open + std::string("in the cache (").size();
  const std::string planner = r.out.substr(from, r.out.find(')', from) - from);
  // another process holds the planner's lock; the job's child waits for it; the job is stopped
  const std::string log = (box.root / "pretrain.log").string();
  const fs::path script = box.root / "wait.sh";
  WriteExecutable(script, "mkdir -p " + fs::path(planner).parent_path().string() + "\nflock -o " +
                              planner + ".lock sleep 60 >/dev/null 2>&1 &\nholder=$!\nsleep 0.2\n" +
                              box.Env() + AFB_BINARY + " sweep pretrain " + dir +
                              " --index 0 --threads 1 > " + log + " 2>&1 &\n" +
                              "pid=$!\n"
                              "for i in $(seq 6000); do\n"
                              "  grep -q 'waiting for another afbench process' " +
                              log +
                              " && break\n"
                              "  sleep 0.01\n"
                              "done\n"
                              "kill -TERM $pid\n"
                              "wait $pid\n"
                              "echo \"exit $?\"\n"
                              "kill $(cat /proc/$holder/task/$holder/children) $holder\n");
  r = afb::testing_util::RunCommand("sh " + script.string());
  const std::string job = afb::ReadFile(log);
  EXPECT_TRUE(Has(job, "waiting for another afbench process")) << job;
  EXPECT_TRUE(Has(r.out, "exit 3")) << r.out << job;
  const nlohmann::json st = nlohmann::json::parse(afb::ReadFile(dir + "/state/pretrain-0.json"));
  EXPECT_EQ(st["state"], "interrupted") << st.dump(2);
  EXPECT_TRUE(Has(st.value("why", ""), "stopped by signal 15 before its training began"))
      << st.dump(2);
}

// Two processes of one pretraining job: the second waits for the first's job lock and writes
// nothing meanwhile, so the state stays the first's; stopped while it waits, it leaves it so too.
// Once the first is gone, the job runs.
TEST(SweepTest, SecondProcessOfAPretrainingJobWaitsAndWritesNothing) {
  const Sandbox box("sweep_pretrain_job_lock");
  const auto [dir, sweep] = SmallGuidedSweep(box, "lock");
  ASSERT_FALSE(::testing::Test::HasFailure());
  // the first process's state, as it would write it
  fs::create_directories(dir + "/state");
  const std::string state_path = dir + "/state/pretrain-0.json";
  const std::string first = "{\"state\": \"running\", \"host\": \"elsewhere\", \"pid\": 1}\n";
  std::ofstream(state_path) << first;
  const std::string log = (box.root / "pretrain.log").string();
  const fs::path script = box.root / "lock.sh";
  WriteExecutable(script,
                  "flock -o " + dir + "/state/pretrain-0.lock sleep 60 >/dev/null 2>&1 &\n" +
                      "holder=$!\nsleep 0.2\n" + box.Env() + AFB_BINARY + " sweep pretrain " + dir +
                      " --index 0 --threads 1 > " + log + " 2>&1 &\n" +
                      "pid=$!\n"
                      "for i in $(seq 6000); do\n"
                      "  grep -q 'waiting for it' " +
                      log +
                      " && break\n"
                      "  sleep 0.01\n"
                      "done\n"
                      "sleep 0.5\n"  // a few rounds of its wait
                      "kill -TERM $pid\n"
                      "wait $pid\n"
                      "echo \"exit $?\"\n"
                      "kill $(cat /proc/$holder/task/$holder/children) $holder\n");
  Result r = afb::testing_util::RunCommand("sh " + script.string());
  const std::string job = afb::ReadFile(log);
  EXPECT_TRUE(Has(job, "pretraining job 0 (maze2d-umaze afdt) is run by another process (pid "))
      << job;
  EXPECT_FALSE(Has(job, "pretraining afdt on")) << job;  // it did not start the training
  EXPECT_TRUE(Has(job,
                  "afbench: interrupted: stopped by signal 15 while waiting for another "
                  "process's pretraining job 0"))
      << job;
  EXPECT_TRUE(Has(r.out, "exit 3")) << r.out << job;
  EXPECT_EQ(afb::ReadFile(state_path), first);
  // the lock is free now: the job runs and its state is its own
  r = box.Cli("sweep pretrain " + dir + " --index 0 --threads 1");
  EXPECT_EQ(r.code, 0) << r.out;
  const nlohmann::json st = nlohmann::json::parse(afb::ReadFile(state_path));
  EXPECT_EQ(st["state"], "done") << st.dump(2);
  EXPECT_NE(st["host"], "elsewhere") << st.dump(2);
}

TEST(SweepTest, BadInputIsOneLineAndKeepsFinishedCells) {
  const Sandbox box("sweep_bad");
  const std::string dir = box.Out() + "/sweep";
  Result r = box.Cli(kSweep + dir);
  ASSERT_EQ(r.code, 0) << r.out;
  const auto before = fs::last_write_time(dir + "/maze2d-umaze/sac/seed-1/progress.csv");

  // flags: one line, nothing written
  const std::string other = " --out " + box.Out() + "/other";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"sweep --tasks maze2d-huge --methods sac", "unknown task 'maze2d-huge'; known tasks: "},
      {"sweep --tasks maze2d-umaze,maze2d-umaze", "listed twice"},
      {"sweep --tasks maze2d-umaze --methods sac,ppo", "unknown method 'ppo'"},
      {"sweep --tasks maze2d-umaze --seeds 2-1", "bad --seeds '2-1'"},
      {"sweep --tasks maze2d-umaze --seeds 0,x", "bad --seeds '0,x'"},
      {"sweep --methods sac", "sweep needs --tasks"},
      {"sweep --tasks maze2d-umaze --backend cloud", "--backend must be local or slurm"},
      {"sweep --tasks maze2d-umaze --preset huge", "unknown preset 'huge'"},
      // a cell that could not run: its batch does not fit in 100 steps
      {"sweep --tasks maze2d-umaze --methods sac",
       "cell 0 (maze2d-umaze SAC seed 0) cannot run: --batch-size 256 is larger than the replay "
       "capacity 100"},
  };
  // each refused in one line naming what is wrong
  auto refused = [&](const std::string& args, const std::string& expect) {
    const Result res = box.Cli(args + other);
    EXPECT_EQ(res.code, 1) << args << "\n" << res.out;
    EXPECT_TRUE(Has(res.out, expect)) << args << "\n" << res.out;
    EXPECT_TRUE(OneLine(res.out)) << args << ": expected one line:\n" << res.out;
  };
  for (const auto& [args, expect] : cases) refused(args + " --steps 100", expect);
  // a setting one of the methods cannot take
  const std::vector<std::pair<std::string, std::string>> settings = {
      {"sweep --tasks maze2d-umaze --methods af-guide,sac --set rtg-target=3",
       "cell 0 (maze2d-umaze SAC seed 0) cannot run: --rtg-target: method SAC has no AFDT "
       "planner"},
      {"sweep --tasks maze2d-umaze --methods sac --set beta=1",
       "cell 0 (maze2d-umaze SAC seed 0) cannot run: --beta: method SAC has no guidance"},
  };
  for (const auto& [args, expect] : settings) refused(args + " --preset smoke", expect);
  EXPECT_FALSE(fs::exists(box.Out() + "/other"));
  EXPECT_TRUE(Has(box.Cli("sweep --tasks x --methods sac" + other).out, "maze2d-umaze, "))
      << "the known tasks are listed";
  EXPECT_TRUE(Has(box.Cli("sweep --tasks maze2d-umaze --methods ppo" + other).out, "af-guide"))
      << "the known methods are listed";

  // --backend slurm without sbatch on PATH
  r = afb::testing_util::RunCommand("PATH=/nonexistent " + box.Env() + AFB_BINARY +
                                    " sweep --backend slurm --tasks maze2d-umaze --methods sac" +
                                    other);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(Has(r.out, "--backend slurm needs sbatch on PATH")) << r.out;
  EXPECT_TRUE(OneLine(r.out)) << r.out;
  EXPECT_FALSE(fs::exists(box.Out() + "/other"));

  // an unreachable controller: sbatch's error line is shown, nothing is recorded as submitted
  const fs::path bin = box.root / "bin";
  WriteExecutable(bin / "sbatch",
                  "#!/bin/sh\necho 'sbatch: error: Batch job submission failed: Unable to "
                  "contact slurm controller (connect failure)' >&2\nexit 1\n");
  WriteExecutable(bin / "squeue", "#!/bin/sh\nexit 0\n");
  WriteExecutable(bin / "scancel", "#!/bin/sh\nexit 0\n");
  const std::string path = "PATH=" + bin.string() + ":/usr/bin:/bin ";
  r = afb::testing_util::RunCommand(path + box.Env() + AFB_BINARY +
                                    " sweep --backend slurm --tasks maze2d-umaze --methods sac "
                                    "--seeds 0 --preset smoke" +
                                    other);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(Has(r.out,
                  "failed (exit 1): sbatch: error: Batch job submission failed: Unable to "
                  "contact slurm controller (connect failure)"))
      << r.out;
  EXPECT_EQ(Count(r.out, "afbench: error:"), 1) << r.out;
  EXPECT_FALSE(fs::exists(box.Out() + "/other/slurm/jobs.json"));

  // the existing sweep folder: other cells, another version, not a sweep
  const std::string same =
      "sweep --backend local --tasks maze2d-umaze --methods sac --preset smoke "
      "--progress never --out " +
      dir;
  r = box.Cli(same + " --steps 1000 --seeds 0-2");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(Has(r.out, "holds a sweep of other cells (2 cells there, 3 asked for")) << r.out;
  EXPECT_TRUE(OneLine(r.out)) << r.out;
  r = box.Cli(same + " --steps 1500 --seeds 0-1");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(Has(r.out, "(1000 steps) there")) << r.out;
  r = box.Cli("sweep resubmit " + box.root.string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(Has(r.out, "is not a sweep folder (no sweep.json)")) << r.out;
  r = box.Cli("sweep resubmit " + dir + " --cells 9");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(Has(r.out, "no cell 9 (the sweep has cells 0-1)")) << r.out;
  r = box.Cli("sweep cell " + dir + " --index 7");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_TRUE(Has(r.out, "no cell 7")) << r.out;

  std::string manifest = afb::ReadFile(dir + "/sweep.json");
  const std::string version = std::string("\"afbench_version\": \"") + AFB_VERSION + "\"";
  ASSERT_TRUE(Has(manifest, version)) << manifest;
  manifest.replace(manifest.find(version), version.size(), "\"afbench_version\": \"0.0.1\"");
  afb::WriteFileAtomic(dir + "/sweep.json", manifest);
  for (const std::string& args : {kSweep + dir, "sweep resubmit " + dir, "sweep status " + dir,
                                  "sweep cell " + dir + " --index 0"}) {
    r = box.Cli(args);
    EXPECT_EQ(r.code, 1) << args << "\n" << r.out;
    EXPECT_TRUE(Has(r.out, "was written by afbench 0.0.1 (sweep format 1); this is afbench"))
        << args << "\n"
        << r.out;
    EXPECT_TRUE(OneLine(r.out)) << args << "\n" << r.out;
  }
  // nothing finished was touched
  EXPECT_EQ(fs::last_write_time(dir + "/maze2d-umaze/sac/seed-1/progress.csv"), before);
  EXPECT_EQ(afb::ReadFile(dir + "/maze2d-umaze/sac/seed-1/checkpoint/LATEST"), "1000");
}

}  // namespace
