#include "algos/online/run_folder.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/provenance.h"
#include "core/stop_signals.h"

namespace afb::online {
namespace fs = std::filesystem;

namespace {

// What afbench writes into a run folder (see the header).
const std::set<std::string>& OwnEntries() {
  static const std::set<std::string> kOwn = {
      "config.json", "progress.csv", "events.log", "trajectories.csv",
      "checkpoint",  "failed.json",  ".lock"};
  return kOwn;
}

// Parses the step of "agent-<step>.bin" / "loop-<step>.bin"; -1 otherwise.
int64_t StepOf(const std::string& name, const std::string& prefix) {
  if (name.rfind(prefix, 0) != 0 || name.size() <= prefix.size() + 4) return -1;
  if (name.substr(name.size() - 4) != ".bin") return -1;
  const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - 4);
  if (digits.empty() || !std::all_of(digits.begin(), digits.end(), ::isdigit)) return -1;
  return std::stoll(digits);
}

}  // namespace

RunLock::RunLock(const std::string& dir) : lock_(dir + "/.lock", FileLock::Mode::kTry) {
  if (!lock_.held())
    Fail(
        "run folder {} is in use by another afbench process (pid {}); wait for it or stop it "
        "({}/.lock)",
        dir, lock_.holder(), dir);
}

void LogEvent(const std::string& dir, const std::string& line) {
  std::ofstream f(dir + "/events.log", std::ios::app);
  f << line << "\n";
}

std::string MachineField() { return fmt::format(" machine=\"{}\"", MachineDescription()); }

bool IsRunFolder(const std::string& dir) {
  const std::string path = dir + "/config.json";
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return false;
  const nlohmann::json j = nlohmann::json::parse(ReadFile(path), nullptr, false);
  return j.is_object() && j.contains("afbench_version") && j.contains("method");
}

void ClearRunFolder(const std::string& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) return;
  if (!fs::is_directory(dir, ec)) Fail("{} is not a folder (--run-dir)", dir);
  if (fs::is_empty(dir, ec)) return;
  // a folder holding nothing but afbench's own entries (a lock, a run that never wrote its
  // config) is afbench's too
  bool only_own = true;
  for (const auto& e : fs::directory_iterator(dir))
    only_own = only_own && OwnEntries().count(e.path().filename().string()) > 0;
  if (!only_own && !IsRunFolder(dir))
    Fail(
        "{} is not an afbench run folder (no config.json of afbench's); --overwrite removes "
        "only run folders (--run-dir)",
        dir);
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (!OwnEntries().count(name) || name == ".lock") continue;  // the lock stays: we hold it
    fs::remove_all(e.path(), ec);
    if (ec) Fail("cannot remove {}: {}", e.path().string(), ec.message());
  }
}

std::vector<int64_t> CheckpointSteps(const std::string& ckpt_dir) {
  std::set<int64_t> agent, loop;
  std::error_code ec;
  if (!fs::is_directory(ckpt_dir, ec)) return {};
  for (const auto& e : fs::directory_iterator(ckpt_dir)) {
    const std::string name = e.path().filename().string();
    if (const int64_t s = StepOf(name, "agent-"); s >= 0) agent.insert(s);
    if (const int64_t s = StepOf(name, "loop-"); s >= 0) loop.insert(s);
  }
  std::vector<int64_t> both;
  std::set_intersection(agent.begin(), agent.end(), loop.begin(), loop.end(),
                        std::back_inserter(both));
  return both;
}

void PruneCheckpoints(const std::string& ckpt_dir, int64_t newest) {
  const std::vector<int64_t> steps = CheckpointSteps(ckpt_dir);
  int64_t previous = -1;
  for (int64_t s : steps)
    if (s < newest) previous = std::max(previous, s);
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(ckpt_dir)) {
    const std::string name = e.path().filename().string();
    int64_t s = StepOf(name, "agent-");
    if (s < 0) s = StepOf(name, "loop-");
    if (s >= 0 && s != newest && s != previous) fs::remove(e.path(), ec);
  }
}

void MarkFailed(const std::string& dir, const RunFailure& f) {
  nlohmann::ordered_json j;
  j["reason"] = f.reason;
  j["step"] = f.step;
  j["quantity"] = f.quantity;
  j["value"] = fmt::format("{}", f.value);  // nan / inf are not JSON numbers
  WriteFileAtomic(dir + "/failed.json", j.dump(2) + "\n");
}

void FailDiverged(const std::string& dir, int64_t step, const char* quantity, double value) {
  MarkFailed(dir, {.reason = "diverged", .step = step, .quantity = quantity, .value = value});
  LogEvent(dir, fmt::format("diverged step={} quantity=\"{}\" value={}", step, quantity, value));
  const std::string latest_path = dir + "/checkpoint/LATEST";
  const std::string kept = fs::exists(latest_path) ? ReadFile(latest_path) : "none";
  Fail(
      "run diverged at env step {}: {} is {}; the run folder is marked failed, its last good "
      "checkpoint (step {}) is kept ({})",
      step, quantity, value, kept, dir);
}

std::optional<RunFailure> ReadFailure(const std::string& dir) {
  const std::string path = dir + "/failed.json";
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return std::nullopt;
  const nlohmann::json j = nlohmann::json::parse(ReadFile(path), nullptr, false);
  RunFailure f;
  f.reason = "failed";
  if (j.is_object()) {
    f.reason = j.value("reason", std::string("failed"));
    f.step = j.value("step", int64_t{0});
    f.quantity = j.value("quantity", std::string());
    try {
      f.value = std::stod(j.value("value", std::string("nan")));
    } catch (const std::exception&) {
      f.value = 0;
    }
  }
  return f;
}

void ThrowInterrupted(const std::string& dir, int64_t step) {
  LogEvent(dir, fmt::format("interrupted step={} signal={}", step, StopSignals::Signal()));
  throw Interrupted(fmt::format(
      "stopped by signal {} at env step {}; its checkpoint is written and the same command "
      "resumes it ({})",
      StopSignals::Signal(), step, dir));
}

}  // namespace afb::online
