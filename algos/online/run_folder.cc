#include "algos/online/run_folder.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <pthread.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "core/atomic_file.h"
#include "core/error.h"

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

std::atomic<int> g_stop_signal{0};
struct sigaction g_old_term, g_old_int;
sigset_t g_old_mask;
int g_installed = 0;
std::thread g_watcher;
std::atomic<bool> g_watcher_stop{false};

extern "C" void OnStopSignal(int sig) { g_stop_signal.store(sig, std::memory_order_relaxed); }

// Parses the step of "agent-<step>.bin" / "loop-<step>.bin"; -1 otherwise.
int64_t StepOf(const std::string& name, const std::string& prefix) {
  if (name.rfind(prefix, 0) != 0 || name.size() <= prefix.size() + 4) return -1;
  if (name.substr(name.size() - 4) != ".bin") return -1;
  const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - 4);
  if (digits.empty() || !std::all_of(digits.begin(), digits.end(), ::isdigit)) return -1;
  return std::stoll(digits);
}

}  // namespace

RunLock::RunLock(const std::string& dir) {
  const std::string path = dir + "/.lock";
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) Fail("cannot open {}: {}", path, std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char buf[32] = {};
    const ssize_t n = ::pread(fd_, buf, sizeof(buf) - 1, 0);
    ::close(fd_);
    fd_ = -1;
    if (err != EWOULDBLOCK) Fail("cannot lock {}: {}", path, std::strerror(err));
    std::string holder = n > 0 ? std::string(buf, size_t(n)) : std::string("?");
    holder.erase(std::remove(holder.begin(), holder.end(), '\n'), holder.end());
    Fail(
        "run folder {} is in use by another afbench process (pid {}); wait for it or stop it "
        "({})",
        dir, holder, path);
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
    // the lock holds without the pid; the message of a second writer then says '?'
  }
}

RunLock::~RunLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
}

void LogEvent(const std::string& dir, const std::string& line) {
  std::ofstream f(dir + "/events.log", std::ios::app);
  f << line << "\n";
}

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

// The signals are blocked in the constructing thread (and so in every thread it starts later:
// the env and GEMM workers) and taken by a thread of their own with sigwait: a signal frame is
// never pushed onto a thread running JIT GEMM code, which keeps data below its stack pointer
// (delivering SIGTERM there corrupted the heap). A handler stays installed for threads made
// before (a test process's worker pool); it only stores the signal.
StopSignals::StopSignals() {
  if (g_installed++ > 0) return;
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;  // system calls go on: only the loop reads the flag
  ::sigaction(SIGTERM, &sa, &g_old_term);
  ::sigaction(SIGINT, &sa, &g_old_int);
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  ::pthread_sigmask(SIG_BLOCK, &set, &g_old_mask);
  g_watcher_stop.store(false);
  g_watcher = std::thread([set] {
    for (;;) {
      int sig = 0;
      if (::sigwait(&set, &sig) != 0) continue;
      if (g_watcher_stop.load()) return;  // the destructor's wake-up
      g_stop_signal.store(sig, std::memory_order_relaxed);
    }
  });
}

StopSignals::~StopSignals() {
  if (--g_installed > 0) return;
  g_watcher_stop.store(true);
  // sigwait returns and the watcher ends by itself (SIGTERM is blocked: it does not kill it)
  ::pthread_kill(g_watcher.native_handle(), SIGTERM);  // NOLINT(bugprone-bad-signal-to-kill-thread)
  g_watcher.join();
  ::pthread_sigmask(SIG_SETMASK, &g_old_mask, nullptr);
  ::sigaction(SIGTERM, &g_old_term, nullptr);
  ::sigaction(SIGINT, &g_old_int, nullptr);
}

bool StopSignals::Requested() { return g_stop_signal.load(std::memory_order_relaxed) != 0; }
int StopSignals::Signal() { return g_stop_signal.load(std::memory_order_relaxed); }
void StopSignals::Clear() { g_stop_signal.store(0, std::memory_order_relaxed); }
void StopSignals::Raise(int sig) { g_stop_signal.store(sig, std::memory_order_relaxed); }

void ThrowInterrupted(const std::string& dir, int64_t step) {
  LogEvent(dir, fmt::format("interrupted step={} signal={}", step, StopSignals::Signal()));
  throw Interrupted(fmt::format(
      "stopped by signal {} at env step {}; its checkpoint is written and the same command "
      "resumes it ({})",
      StopSignals::Signal(), step, dir));
}

}  // namespace afb::online
