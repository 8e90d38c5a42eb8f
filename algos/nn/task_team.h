// TaskTeam: a few persistent threads that run n independent tasks; Run returns when all are done.
//
// For the learner's coarse parallelism (whole networks per task). Tasks are claimed from an
// atomic counter, so which thread runs which task varies, but tasks never share outputs: the
// arithmetic, and so every result, is the same for any thread count. Workers spin briefly
// and then sleep on a futex (std::atomic::wait), so a loaded machine does not turn waiting
// into burnt cycles (OpenMP's default spin-wait made 2-thread runs 5x slower there). Run()
// allocates nothing. One Run() at a time, from the owner's thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>
#include <type_traits>
#include <vector>

#include "core/error.h"

namespace afb::nn {

class TaskTeam {
 public:
  // threads >= 1; the caller of Run() is one of them, so threads - 1 workers are started.
  explicit TaskTeam(int threads = 1) {
    AFB_CHECK_GE(threads, 1, "TaskTeam threads");
    for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { WorkerLoop(); });
  }
  ~TaskTeam() {
    stop_.store(true);
    generation_.fetch_add(1);
    generation_.notify_all();
    for (auto& w : workers_) w.join();
  }
  TaskTeam(const TaskTeam&) = delete;
  TaskTeam& operator=(const TaskTeam&) = delete;

  int threads() const { return int(workers_.size()) + 1; }

  // Calls f(i) for i in [0, n); returns when every call has returned. f must not throw.
  template <typename F>
  void Run(int n, F&& f) {
    if (workers_.empty() || n <= 1) {
      for (int i = 0; i < n; ++i) f(i);
      return;
    }
    using Fn = std::remove_reference_t<F>;
    // Every worker is parked (it finished the previous generation), so these plain writes
    // race with nothing; the release increment of generation_ publishes them.
    ctx_ = static_cast<void*>(&f);
    call_ = [](void* ctx, int i) { (*static_cast<Fn*>(ctx))(i); };
    n_ = n;
    next_.store(0, std::memory_order_relaxed);
    finished_.store(0, std::memory_order_relaxed);
    generation_.fetch_add(1, std::memory_order_release);
    generation_.notify_all();
    Work();
    // wait until every worker has been through this generation (so all tasks are done)
    const int workers = int(workers_.size());
    for (int spin = 0;; ++spin) {
      const int f_now = finished_.load(std::memory_order_acquire);
      if (f_now == workers) break;
      if (spin < kSpins)
        Pause();
      else
        finished_.wait(f_now);
    }
  }

 private:
  static constexpr int kSpins = 2000;
  static void Pause() {
#if defined(__x86_64__)
    __builtin_ia32_pause();
#endif
  }

  // Claims and runs tasks until none are left.
  void Work() {
    for (;;) {
      const int i = next_.fetch_add(1, std::memory_order_relaxed);
      if (i >= n_) return;
      call_(ctx_, i);
    }
  }

  // Each worker takes part in every generation exactly once (Run waits for all of them).
  void WorkerLoop() {
    // generation_ is 0 until the first Run(), which may start before this thread does: reading
    // it here could skip that generation and deadlock Run().
    uint64_t seen = 0;
    for (;;) {
      for (int spin = 0; generation_.load(std::memory_order_acquire) == seen; ++spin) {
        if (spin < kSpins)
          Pause();
        else
          generation_.wait(seen, std::memory_order_acquire);
      }
      ++seen;
      if (stop_.load()) return;
      Work();
      finished_.fetch_add(1, std::memory_order_release);
      finished_.notify_one();
    }
  }

  std::vector<std::thread> workers_;
  std::atomic<uint64_t> generation_{0};
  std::atomic<bool> stop_{false};
  std::atomic<int> next_{0}, finished_{0};
  void* ctx_ = nullptr;
  void (*call_)(void*, int) = nullptr;
  int n_ = 0;
};

}  // namespace afb::nn
