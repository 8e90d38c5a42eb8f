#include "core/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace afb {

std::string FormatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long t = std::lround(s);
  if (t >= 3600) return fmt::format("{}h{:02}m", t / 3600, (t % 3600) / 60);
  if (t >= 60) return fmt::format("{}m{:02}s", t / 60, t % 60);
  return fmt::format("{}s", t);
}

std::string FormatCount(double n) {
  if (n >= 1e9) return fmt::format("{:.2f}G", n / 1e9);
  if (n >= 1e6) return fmt::format("{:.2f}M", n / 1e6);
  if (n >= 1e3) return fmt::format("{:.1f}k", n / 1e3);
  return fmt::format("{:.0f}", n);
}

ProgressBar::ProgressBar(std::string label, int64_t total, Mode mode)
    : label_(std::move(label)), total_(total) {
  enabled_ = mode == Mode::kAlways || (mode == Mode::kAuto && ::isatty(STDERR_FILENO));
}

ProgressBar::~ProgressBar() {
  if (!finished_) Finish();
}

std::string ProgressBar::Line() const {
  const double elapsed = watch_.Seconds();
  const double rate = elapsed > 0 ? static_cast<double>(done_ - start_) / elapsed : 0.0;
  const double frac = total_ > 0 ? std::min(1.0, static_cast<double>(done_) / total_) : 0.0;
  constexpr int kWidth = 24;
  const int filled = static_cast<int>(frac * kWidth);
  std::string bar(filled, '#');
  bar.resize(kWidth, '.');
  const double eta = rate > 0 ? static_cast<double>(total_ - done_) / rate : NAN;
  return fmt::format("{} [{}] {:3.0f}% {}/{} {}/s elapsed {} eta {}{}{}", label_, bar, 100.0 * frac,
                     FormatCount(done_), FormatCount(total_), FormatCount(rate),
                     FormatDuration(elapsed), finished_ ? "0s" : FormatDuration(eta),
                     status_.empty() ? "" : "  ", status_);
}

void ProgressBar::StartAt(int64_t done) {
  start_ = done;
  done_ = done;
  watch_.Restart();
}

void ProgressBar::Update(int64_t done, const std::string& status) {
  done_ = done;
  if (!status.empty()) status_ = status;
  if (!enabled_) return;
  const double now = watch_.Seconds();
  if (last_draw_ >= 0 && now - last_draw_ < 0.1 && done_ < total_) return;
  last_draw_ = now;
  std::fprintf(stderr, "\r\033[2K%s", Line().c_str());
  std::fflush(stderr);
}

void ProgressBar::Finish() {
  if (finished_) return;
  finished_ = true;
  if (!enabled_) return;
  std::fprintf(stderr, "\r\033[2K%s\n", Line().c_str());
  std::fflush(stderr);
}

}  // namespace afb
