#include "suite/core/error.h"

#include <gtest/gtest.h>

namespace afb {
namespace {

TEST(ErrorTest, CheckCarriesConditionMessageAndLocation) {
  try {
    AFB_CHECK(1 + 1 == 3, "arithmetic is {}", "broken");
    FAIL() << "no throw";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("1 + 1 == 3"), std::string::npos) << what;
    EXPECT_NE(what.find("arithmetic is broken"), std::string::npos) << what;
    EXPECT_NE(what.find("tests/core/error_test.cc"), std::string::npos) << what;
  }
}

TEST(ErrorTest, CompareChecksCarryBothValues) {
  const int num_envs = 3;
  try {
    AFB_CHECK_EQ(num_envs, 4, "num_envs of the action batch");
    FAIL() << "no throw";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("(3 vs 4)"), std::string::npos) << what;
    EXPECT_NE(what.find("num_envs of the action batch"), std::string::npos) << what;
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
