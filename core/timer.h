// Wall-clock timing: a stopwatch and named accumulators for timing tables.
#pragma once

#include <chrono>
#include <map>
#include <string>

namespace afb {

class Stopwatch {
 public:
  Stopwatch() : start_(Clock::now()) {}
  void Restart() { start_ = Clock::now(); }
  double Seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

// The seconds f() takes.
template <typename F>
double SecondsOf(F&& f) {
  const Stopwatch watch;
  f();
  return watch.Seconds();
}

// Sums of seconds and counts per named phase ("env", "planner", "update", ...).
class TimingTable {
 public:
  struct Entry {
    double seconds = 0.0;
    long long count = 0;
  };
  void Add(const std::string& name, double seconds, long long count = 1) {
    Entry& e = entries_[name];
    e.seconds += seconds;
    e.count += count;
  }
  const std::map<std::string, Entry>& entries() const { return entries_; }
  void Clear() { entries_.clear(); }

 private:
  std::map<std::string, Entry> entries_;
};

// Adds the lifetime of the scope to table[name].
class ScopedTimer {
 public:
  ScopedTimer(TimingTable* table, std::string name) : table_(table), name_(std::move(name)) {}
  ~ScopedTimer() {
    if (table_) table_->Add(name_, watch_.Seconds());
  }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  TimingTable* table_;
  std::string name_;
  Stopwatch watch_;
};

}  // namespace afb
