// The source commit this binary was built from (captured at build time, so a copied or older
// binary reports its own sources, not whatever the checkout holds when it runs).
#pragma once

#include <string>

namespace afb {

// Full hash of HEAD when the binary was built, with "-dirty" when tracked files differed from
// it; "unknown" when built outside a git checkout.
std::string BuildCommit();
// The same with the hash shortened to 12 characters.
std::string BuildCommitShort();

}  // namespace afb
