#include "core/error.h"

#include <gtest/gtest.h>

namespace afb {
namespace {

// A check with a message is a user-facing validation: the message alone, no expression and no
// source location (the error contract). Without a message it is an invariant of afbench's own:
// InternalError, with the expression and the location for the bug report.
TEST(ErrorTest, CheckWithAMessageIsTheMessageAloneWithoutOneAnInternalError) {
  try {
    AFB_CHECK(1 + 1 == 3, "arithmetic is {}", "broken");
    FAIL() << "no throw";
  } catch (const InternalError& e) {
    FAIL() << "a check with a message is not internal: " << e.what();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "arithmetic is broken");
  }
  try {
    AFB_CHECK(1 + 1 == 3);
    FAIL() << "no throw";
  } catch (const InternalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("1 + 1 == 3"), std::string::npos) << what;
    EXPECT_NE(what.find("tests/core/error_test.cc"), std::string::npos) << what;
  }
}

TEST(ErrorTest, CompareChecksCarryBothValues) {
  const int num_envs = 3;
  try {
    AFB_CHECK_EQ(num_envs, 4, "num_envs of the action batch");
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "num_envs of the action batch: 3 is not == 4");
  }
  try {
    AFB_CHECK_EQ(num_envs, 4);
    FAIL() << "no throw";
  } catch (const InternalError& e) {
    EXPECT_NE(std::string(e.what()).find("(3 vs 4)"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(AFB_CHECK_LT(1, 2));
  EXPECT_THROW(AFB_CHECK_GE(1.0, 2.0), Error);
}

TEST(ErrorTest, FailFormats) {
  try {
    Fail("unknown task '{}'", "hopper-random");
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "unknown task 'hopper-random'");
  }
}

}  // namespace
}  // namespace afb
