#include "core/stop_signals.h"

#include <pthread.h>

#include <atomic>
#include <csignal>
#include <thread>

namespace afb {
namespace {

std::atomic<int> g_stop_signal{0};
struct sigaction g_old_term, g_old_int, g_old_usr1;
sigset_t g_old_mask;
int g_installed = 0;
// a pointer, not a std::thread: a process that calls std::exit while a StopSignals object lives
// must not meet a joinable thread among its static destructors (std::terminate)
std::thread* g_watcher = nullptr;
std::atomic<bool> g_watcher_stop{false};

extern "C" void OnStopSignal(int sig) { g_stop_signal.store(sig, std::memory_order_relaxed); }

}  // namespace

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
  ::sigaction(SIGUSR1, &sa, &g_old_usr1);
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGUSR1);
  ::pthread_sigmask(SIG_BLOCK, &set, &g_old_mask);
  g_watcher_stop.store(false);
  g_watcher = new std::thread([set] {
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
  const pthread_t watcher = g_watcher->native_handle();
  ::pthread_kill(watcher, SIGTERM);  // NOLINT(bugprone-bad-signal-to-kill-thread)
  g_watcher->join();
  delete g_watcher;
  g_watcher = nullptr;
  ::pthread_sigmask(SIG_SETMASK, &g_old_mask, nullptr);
  ::sigaction(SIGTERM, &g_old_term, nullptr);
  ::sigaction(SIGINT, &g_old_int, nullptr);
  ::sigaction(SIGUSR1, &g_old_usr1, nullptr);
}

bool StopSignals::Requested() { return g_stop_signal.load(std::memory_order_relaxed) != 0; }
int StopSignals::Signal() { return g_stop_signal.load(std::memory_order_relaxed); }
void StopSignals::Clear() { g_stop_signal.store(0, std::memory_order_relaxed); }
void StopSignals::Raise(int sig) { g_stop_signal.store(sig, std::memory_order_relaxed); }

}  // namespace afb
