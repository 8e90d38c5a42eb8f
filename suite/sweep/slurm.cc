#include "suite/sweep/slurm.h"

#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <utility>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/timer.h"
#include "suite/runner.h"
#include "suite/sweep/util.h"

namespace afb::sweep {
namespace {

namespace fs = std::filesystem;

// The text of an sbatch script. sbatch reads each #SBATCH line into words: a space ends an
// unquoted word and an unquoted `#` starts a comment, a double-quoted word holds both, and `\`
// escapes the next character (inside the quotes too). A newline ends the line, so a value holding
// one would cut its line short and could add an #SBATCH line of its own. --output is a filename
// pattern besides: `%a` is the array task, `%%` a literal `%`, and one `\` anywhere turns every
// replacement off.

// Characters that mean nothing to a shell or to sbatch's #SBATCH parser: a word of only these
// needs no quotes.
constexpr const char* kPlainChars =
    "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789@%+=:,./-_";

bool IsPlain(const std::string& s) {
  return !s.empty() && s.find_first_not_of(kPlainChars) == std::string::npos;
}

// One shell word: single-quoted unless plain, a ' inside as '\''.
std::string ShellQuote(const std::string& s) {
  if (IsPlain(s)) return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The last non-empty line of a program's output.
std::string LastLine(const std::string& text) {
  std::string last;
  size_t start = 0;
  while (start < text.size()) {
    size_t nl = text.find('\n', start);
    if (nl == std::string::npos) nl = text.size();
    const std::string line = text.substr(start, nl - start);
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
    start = nl + 1;
  }
  return last;
}

// The argument the script body leaves to the shell, double-quoted: the array task of the job.
constexpr const char* kArrayTaskId = "$SLURM_ARRAY_TASK_ID";

// An #SBATCH value: as it is when plain, else double-quoted (CheckSbatchText has refused what
// the quotes cannot hold).
std::string SbatchValue(const std::string& value) {
  return IsPlain(value) ? value : "\"" + value + "\"";
}

// A folder as the literal start of an --output filename pattern: each `%` doubled.
std::string PatternLiteral(const std::string& path) {
  std::string out;
  for (char c : path) out += c == '%' ? std::string("%%") : std::string(1, c);
  return out;
}

// One sbatch script: the #SBATCH header, a comment, the command. `output` is a filename
// pattern (PatternLiteral for its folder).
std::string SbatchScript(const std::string& job_name, const std::string& array,
                         const std::string& output, const SlurmOptions& s, bool requeue,
                         const std::string& comment, const std::vector<std::string>& argv) {
  std::string t = "#!/bin/bash\n";
  t += "#SBATCH --job-name=" + SbatchValue(job_name) + "\n";
  if (!array.empty()) t += "#SBATCH --array=" + array + "\n";
  t += "#SBATCH --output=" + SbatchValue(output) + "\n";
  t += "#SBATCH --open-mode=append\n";
  t += fmt::format("#SBATCH --cpus-per-task={}\n", s.cpus_per_task);
  if (!s.partition.empty()) t += "#SBATCH --partition=" + SbatchValue(s.partition) + "\n";
  if (!s.time.empty()) t += "#SBATCH --time=" + SbatchValue(s.time) + "\n";
  if (!s.mem.empty()) t += "#SBATCH --mem=" + SbatchValue(s.mem) + "\n";
  t += requeue ? "#SBATCH --requeue\n" : "#SBATCH --no-requeue\n";
  // 120 s before the time limit the cell gets SIGUSR1: its run checkpoints and it is requeued
  if (requeue) t += "#SBATCH --signal=B:USR1@120\n";
  t += comment;
  std::string cmd;
  for (const std::string& a : argv) {
    if (!cmd.empty()) cmd += ' ';
    cmd += a == kArrayTaskId ? "\"" + a + "\"" : ShellQuote(a);
  }
  t += "exec " + cmd + "\n";
  return t;
}

// sbatch --parsable: the job id, or afb::Error with sbatch's own error line.
std::string Sbatch(const std::vector<std::string>& args,
                   const std::vector<std::string>& submitted) {
  std::vector<std::string> argv = {"sbatch", "--parsable"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::string out, err;
  const int code = runner::RunCaptured(argv, &out, &err);
  std::string id = LastLine(out).substr(0, LastLine(out).find(';'));
  if (code != 0 || id.empty() || id.find_first_not_of("0123456789") != std::string::npos) {
    // take back what this submission queued already, so a retry does not run cells twice
    if (!submitted.empty()) {
      std::vector<std::string> cancel = {"scancel"};
      cancel.insert(cancel.end(), submitted.begin(), submitted.end());
      std::string o2, e2;
      runner::RunCaptured(cancel, &o2, &e2);
    }
    const std::string why = LastLine(err).empty() ? LastLine(out) : LastLine(err);
    Fail("sbatch {} failed (exit {}): {}", args.back(), code, why.empty() ? "no output" : why);
  }
  return id;
}

}  // namespace

void CheckSbatchText(const std::string& what, const std::string& value) {
  for (char c : value)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      Fail(
          "{} has a newline or control character (only printable text can go into an #SBATCH "
          "line)",
          what);
  if (value.find('"') != std::string::npos)
    Fail(
        "{} has a double quote (\"), which cannot go into the double-quoted value of an #SBATCH "
        "line",
        what);
  if (value.find('\\') != std::string::npos)
    Fail(
        "{} has a backslash, which sbatch reads as an escape in an #SBATCH line (and which turns "
        "off %a in an --output file name)",
        what);
}

void CheckManifestSbatchText(const Manifest& m, const std::string& dir) {
  const std::string in = " in " + ManifestPath(dir);
  CheckSbatchText("slurm.partition" + in, m.slurm.partition);
  CheckSbatchText("slurm.time" + in, m.slurm.time);
  CheckSbatchText("slurm.mem" + in, m.slurm.mem);
  CheckSbatchText("name" + in, m.name);
}

void SubmitSlurm(const Manifest& m, const std::string& dir, const std::vector<int>& cells,
                 const std::vector<int>& pretrain, const SubmitOptions& o) {
  const std::string self = runner::SelfPath();
  const SlurmOptions& s = o.slurm;
  const std::string sdir = dir + "/slurm", logs = dir + "/logs";
  MakeDirs(sdir);
  MakeDirs(logs);
  const std::string tag = m.name, log_pattern = PatternLiteral(logs);

  // the scripts: pretraining array, cell array, report
  const std::string pre_path = sdir + "/pretrain.sbatch", cells_path = sdir + "/cells.sbatch",
                    report_path = sdir + "/report.sbatch";
  std::vector<std::pair<std::string, std::string>> scripts;
  if (!pretrain.empty())
    scripts.emplace_back(
        pre_path,
        SbatchScript("afb-pretrain-" + tag, Ranges(pretrain), log_pattern + "/pretrain-%a.out", s,
                     true,
                     "# afbench sweep: planner pretraining job <index> of sweep.json (dataset "
                     "made first if missing; the planner cache makes a rerun instant)\n",
                     {self, "sweep", "pretrain", dir, "--index", kArrayTaskId}));
  scripts.emplace_back(
      cells_path,
      SbatchScript("afb-cells-" + tag, Ranges(cells), log_pattern + "/cell-%a.out", s, true,
                   "# afbench sweep: one (task, method, seed) cell per array task, the index is "
                   "the cell's in sweep.json.\n# A complete run folder is skipped, a "
                   "checkpointed one resumed (also after a requeue).\n",
                   {self, "sweep", "cell", dir, "--index", kArrayTaskId}));
  SlurmOptions report_opts = s;
  report_opts.cpus_per_task = 1;
  scripts.emplace_back(
      report_path,
      SbatchScript("afb-report-" + tag, "", log_pattern + "/report.out", report_opts, false,
                   "# afbench sweep: the report over whatever run folders "
                   "exist (runs after the cells, finished or not)\n",
                   ReportArgv(m, dir, self)));
  for (const auto& [path, text] : scripts) WriteFileAtomic(path, text);
  const std::string dep_cells = pretrain.empty() ? "" : "--dependency=afterok:<pretrain job>";
  std::vector<std::string> commands;
  if (!pretrain.empty()) commands.push_back("sbatch --parsable " + ShellQuote(pre_path));
  commands.push_back("sbatch --parsable " +
                     (pretrain.empty() ? "" : dep_cells + " --kill-on-invalid-dep=yes ") +
                     ShellQuote(cells_path));
  commands.push_back("sbatch --parsable --dependency=afterany:<cells job> " +
                     ShellQuote(report_path));
  if (cells.back() > 1000)
    fmt::print(
        "note: cell index {} is above Slurm's default MaxArraySize (1001); the cluster "
        "must allow it\n",
        cells.back());
  if (o.dry_run) {
    fmt::print("slurm scripts (--dry-run: nothing submitted):\n");
    for (const auto& [path, text] : scripts) fmt::print("--- {}\n{}", path, text);
    fmt::print("--- submitted with\n");
    for (const std::string& c : commands) fmt::print("{}\n", c);
    return;
  }

  // submit: pretraining, then the cells after it (afterok), the report after them (afterany)
  std::vector<std::string> submitted;
  std::string pre_job, cells_job, report_job;
  if (!pretrain.empty()) {
    pre_job = Sbatch({pre_path}, submitted);
    submitted.push_back(pre_job);
  }
  std::vector<std::string> cell_args;
  if (!pre_job.empty())
    cell_args = {"--dependency=afterok:" + pre_job, "--kill-on-invalid-dep=yes"};
  cell_args.push_back(cells_path);
  cells_job = Sbatch(cell_args, submitted);
  submitted.push_back(cells_job);
  report_job = Sbatch({"--dependency=afterany:" + cells_job, report_path}, submitted);

  // the record of submissions (slurm/jobs.json)
  const std::string jobs_path = sdir + "/jobs.json";
  json jobs = fs::exists(jobs_path) ? json::parse(ReadFile(jobs_path), nullptr, false) : json();
  if (!jobs.is_array()) jobs = json::array();
  jobs.push_back({{"submitted", Now()},
                  {"pretrain_job", pre_job},
                  {"pretrain", pretrain},
                  {"cells_job", cells_job},
                  {"cells", cells},
                  {"report_job", report_job}});
  WriteFileAtomic(jobs_path, jobs.dump(2) + "\n");
  fmt::print("submitted: {}cells job {} (array {}), report job {} (afterany)\n",
             pre_job.empty()
                 ? ""
                 : fmt::format("pretraining job {} (array {}), ", pre_job, Ranges(pretrain)),
             cells_job, Ranges(cells), report_job);
  fmt::print("  follow it: afbench sweep status {}\n", dir);
  std::fflush(stdout);
  if (!o.wait) return;

  // --wait: until the report job has left the queue
  Stopwatch watch;
  int errors = 0;
  while (true) {
    std::string out, err;
    const int code =
        runner::RunCaptured({"squeue", "-h", "-j", report_job, "-o", "%A"}, &out, &err);
    if (code == 0 && LastLine(out).empty()) break;
    if (code != 0) {
      if (err.find("Invalid job id") != std::string::npos) break;  // finished and purged
      if (++errors > 30) Fail("squeue keeps failing: {}", LastLine(err));
    }
    std::this_thread::sleep_for(std::chrono::seconds(2));
  }
  fmt::print("sweep jobs finished after {}\n", FormatDuration(watch.Seconds()));
}

}  // namespace afb::sweep
