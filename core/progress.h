// A progress bar for long loops: count, rate, ETA and a caller-supplied status (loss, score).
// Redraws at most 10 times a second on a terminal; prints nothing when stderr is not a terminal
// (logs and CI stay clean), unless forced on.
#pragma once

#include <cstdint>
#include <string>

#include "core/timer.h"

namespace afb {

class ProgressBar {
 public:
  enum class Mode { kAuto, kAlways, kNever };
  ProgressBar(std::string label, int64_t total, Mode mode = Mode::kAuto);
  ~ProgressBar();  // Finish() if not yet finished.

  // Sets the absolute count and an optional status string; redraws if due.
  void Update(int64_t done, const std::string& status = "");
  void Add(int64_t n, const std::string& status = "") { Update(done_ + n, status); }
  // A loop resumed at `done`: the rate and the ETA count from here and now.
  void StartAt(int64_t done);
  // Draws the final line and a newline.
  void Finish();

  bool enabled() const { return enabled_; }
  // Formats the current line (used by tests and the redraw).
  std::string Line() const;

 private:
  std::string label_;
  int64_t total_;
  int64_t done_ = 0;
  int64_t start_ = 0;  // the count the rate is measured from
  std::string status_;
  bool enabled_;
  bool finished_ = false;
  Stopwatch watch_;
  double last_draw_ = -1.0;
};

// "1h02m", "3m05s", "12s".
std::string FormatDuration(double seconds);
// "12.3k", "4.56M".
std::string FormatCount(double n);

}  // namespace afb
