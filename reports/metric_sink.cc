#include "reports/metric_sink.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace afb::reports {
namespace {

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::string RowLine(const MetricRow& r) {
  return fmt::format("{},{},{},{},{},{:.9g},{:.3f}\n", r.task, r.method, r.seed, r.env_step,
                     r.metric, r.value, r.wall_s);
}

}  // namespace

MetricSink::MetricSink(std::string path, std::string task, std::string method, int seed,
                       int64_t keep_until_step)
    : path_(std::move(path)), task_(std::move(task)), method_(std::move(method)), seed_(seed) {
  for (const std::string* s : {&task_, &method_})
    AFB_CHECK(s->find(',') == std::string::npos, "metric names cannot hold commas: '{}'", *s);
  // Rewrite the kept prefix atomically, then append.
  std::string kept = std::string(kMetricHeader) + "\n";
  if (keep_until_step >= 0 && std::filesystem::exists(path_)) {
    for (const MetricRow& r : ReadMetrics(path_))
      if (r.env_step <= keep_until_step) kept += RowLine(r);
  }
  WriteFileAtomic(path_, kept);
  file_ = std::fopen(path_.c_str(), "a");
  if (!file_) Fail("cannot append to {}: {}", path_, std::strerror(errno));
}

MetricSink::~MetricSink() {
  if (file_) std::fclose(file_);  // Log already wrote every row out; nothing left to lose here
}

void MetricSink::FailAppend(int err) const {
  afb::Fail("cannot append to {}: {}", path_, std::strerror(err != 0 ? err : EIO));
}

void MetricSink::Log(int64_t env_step, std::string_view metric, double value, double wall_s) {
  MetricRow r{task_, method_, seed_, env_step, std::string(metric), value, wall_s};
  const std::string line = RowLine(r);
  // Each row goes to the kernel now (a few rows per evaluation), so a full disk (ENOSPC, EFBIG)
  // fails the Log that lost the row instead of a later flush, or silently in the destructor.
  errno = 0;
  if (std::fwrite(line.data(), 1, line.size(), file_) != line.size()) FailAppend(errno);
  if (std::fflush(file_) != 0) FailAppend(errno);
}

void MetricSink::Flush() {
  errno = 0;
  if (std::fflush(file_) != 0) FailAppend(errno);
  if (::fsync(fileno(file_)) != 0) FailAppend(errno);
}

std::vector<MetricRow> ReadMetrics(const std::string& path) {
  const std::string text = ReadFile(path);
  std::istringstream in(text);
  std::string line;
  std::vector<MetricRow> rows;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (lineno == 1) {
      if (line != kMetricHeader) Fail("{}: not a metrics CSV (header '{}')", path, line);
      continue;
    }
    if (line.empty()) continue;
    // A last line without its newline was cut short by a crash mid-write: skip it.
    const bool torn = in.peek() == EOF && !text.empty() && text.back() != '\n';
    const auto f = SplitCsv(line);
    try {
      if (f.size() != 7) Fail("{}:{}: expected 7 fields, found {}", path, lineno, f.size());
      rows.push_back(
          {f[0], f[1], std::stoi(f[2]), std::stoll(f[3]), f[4], std::stod(f[5]), std::stod(f[6])});
    } catch (const Error&) {
      if (torn) break;
      throw;
    } catch (const std::exception&) {
      if (torn) break;
      Fail("{}:{}: malformed row '{}'", path, lineno, line);
    }
  }
  return rows;
}

std::vector<MetricRow> ReadMetricsTree(const std::string& root) {
  std::vector<std::string> files;
  std::error_code ec;
  for (auto it = std::filesystem::recursive_directory_iterator(root, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec))
    if (it->path().filename() == "progress.csv") files.push_back(it->path().string());
  if (ec) Fail("cannot read run folder {}: {}", root, ec.message());
  std::sort(files.begin(), files.end());
  std::vector<MetricRow> rows;
  for (const auto& f : files) {
    auto r = ReadMetrics(f);
    rows.insert(rows.end(), r.begin(), r.end());
  }
  return rows;
}

int64_t LastEventStep(const std::string& run_dir, std::string_view event) {
  std::ifstream in(run_dir + "/events.log");
  const std::string prefix = std::string(event) + " step=";
  int64_t step = -1;
  for (std::string line; std::getline(in, line);)
    if (line.rfind(prefix, 0) == 0) {
      try {
        step = std::stoll(line.substr(prefix.size()));
      } catch (const std::exception&) {
        // a torn last line: the one before it stands
      }
    }
  return step;
}

int64_t LatestCheckpointStep(const std::string& run_dir) {
  const std::string latest = run_dir + "/checkpoint/LATEST";
  if (!std::filesystem::exists(latest)) return 0;
  try {
    return std::stoll(ReadFile(latest));
  } catch (const std::exception&) {
    return 0;
  }
}

bool RunFolderFinished(const std::string& run_dir, int64_t total_steps) {
  return total_steps > 0 && (LatestCheckpointStep(run_dir) >= total_steps ||
                             LastEventStep(run_dir, "finish") >= total_steps);
}

}  // namespace afb::reports
