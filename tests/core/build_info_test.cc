#include "core/build_info.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <regex>
#include <string>

namespace afb {
namespace {

// The build captured HEAD of this checkout: a full hash (plus "-dirty" when built from
// uncommitted changes), and the short form is its 12-character prefix.
TEST(BuildInfoTest, CommitIsTheBuildsHead) {
  const std::string full = BuildCommit(), short_form = BuildCommitShort();
  if (full == "unknown") GTEST_SKIP() << "built outside a git checkout";
  ASSERT_TRUE(std::regex_match(full, std::regex("[0-9a-f]{40}(-dirty)?"))) << full;
  EXPECT_EQ(short_form, full.substr(0, 12) + (full.size() > 40 ? "-dirty" : "")) << short_form;
  // The hash names a commit of the source tree's history.
  const std::string cmd = std::string("git -C '") + AFB_SOURCE_DIR + "' cat-file -t " +
                          full.substr(0, 40) + " 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[32] = {};
  const bool read = fgets(buf, sizeof buf, p) != nullptr;
  pclose(p);
  EXPECT_TRUE(read && std::string(buf).rfind("commit", 0) == 0) << cmd;
}

}  // namespace
}  // namespace afb
