#include "core/error.h"

#include <cstring>

namespace afb::detail {

void ThrowCheck(const char* expr, const char* file, int line, const std::string& msg) {
  // Keep only the path below the source tree so messages stay short.
  const char* rel = file;
  const char* root = AFB_SOURCE_DIR "/";
  if (std::strncmp(file, root, std::strlen(root)) == 0) rel = file + std::strlen(root);
  if (!msg.empty() && msg.front() != '(') throw Error(msg);
  throw InternalError(
      fmt::format("check failed: {} {}[{}:{}]", expr, msg.empty() ? "" : msg + " ", rel, line));
}

}  // namespace afb::detail
