// Where numbers came from: the machine and the source commit, stated beside every table.
#pragma once

#include <string>

namespace afb {

// "Intel(R) Xeon(R) Platinum 8375C CPU @ 2.90GHz (2 cores)" from /proc/cpuinfo and the online
// core count.
std::string MachineDescription();

// The commit this binary was built from (core/build_info.h): 12 hex digits, "-dirty"
// when it was built from uncommitted changes, "unknown" outside a git checkout.
std::string SourceCommit();

}  // namespace afb
