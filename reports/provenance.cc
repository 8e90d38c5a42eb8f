#include "reports/provenance.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

namespace afb::reports {
namespace {

// stdout of a shell command (stderr discarded); sets *ok to whether it exited with 0.
std::string Capture(const std::string& command, bool* ok) {
  std::string out;
  FILE* p = popen((command + " 2>/dev/null").c_str(), "r");
  if (p == nullptr) {
    *ok = false;
    return out;
  }
  char buf[256];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), p)) > 0) out.append(buf, n);
  *ok = pclose(p) == 0;
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

}  // namespace

std::string MachineDescription() {
  std::ifstream f("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      if (colon != std::string::npos && colon + 2 <= line.size()) model = line.substr(colon + 2);
      break;
    }
  return fmt::format("{} ({} cores)", model, sysconf(_SC_NPROCESSORS_ONLN));
}

std::string SourceCommit() {
  static const std::string commit = [] {
    const std::string git = fmt::format("git -C '{}'", AFB_SOURCE_DIR);
    bool ok = false;
    std::string head = Capture(git + " rev-parse --short=12 HEAD", &ok);
    if (!ok || head.empty()) return std::string("unknown");
    const std::string changes = Capture(git + " status --porcelain --untracked-files=no", &ok);
    if (ok && !changes.empty()) head += "-dirty";
    return head;
  }();
  return commit;
}

}  // namespace afb::reports
