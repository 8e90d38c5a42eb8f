// Where numbers came from: the machine and the source commit, stated beside every table.
#pragma once

#include <string>

namespace afb::reports {

// "Intel(R) Xeon(R) Platinum 8375C CPU @ 2.90GHz (2 cores)" from /proc/cpuinfo and the online
// core count.
std::string MachineDescription();

// The source tree's commit at run time: `git rev-parse --short=12 HEAD` in AFB_SOURCE_DIR, with
// "-dirty" when tracked files differ from it; "unknown" when the binary runs outside a checkout
// (or git is missing).
std::string SourceCommit();

}  // namespace afb::reports
