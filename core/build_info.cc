#include "core/build_info.h"

#include "afb_build_commit.h"

namespace afb {

std::string BuildCommit() {
  std::string head = AFB_BUILD_COMMIT;
  return head + (AFB_BUILD_DIRTY && head != "unknown" ? "-dirty" : "");
}

std::string BuildCommitShort() {
  std::string head = AFB_BUILD_COMMIT;
  if (head == "unknown") return head;
  return head.substr(0, 12) + (AFB_BUILD_DIRTY ? "-dirty" : "");
}

}  // namespace afb
