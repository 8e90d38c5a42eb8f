#include "core/provenance.h"

#include <fmt/format.h>
#include <unistd.h>

#include <fstream>

#include "core/build_info.h"

namespace afb {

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

std::string SourceCommit() { return BuildCommitShort(); }

}  // namespace afb
