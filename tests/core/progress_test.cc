#include "core/progress.h"

#include <gtest/gtest.h>

namespace afb {
namespace {

TEST(ProgressTest, LineShowsCountsPercentAndStatus) {
  ProgressBar bar("pretrain", 1000, ProgressBar::Mode::kNever);
  EXPECT_FALSE(bar.enabled());
  bar.Update(250, "loss 0.123");
  const std::string line = bar.Line();
  EXPECT_NE(line.find("pretrain"), std::string::npos) << line;
  EXPECT_NE(line.find(" 25%"), std::string::npos) << line;
  EXPECT_NE(line.find("250/1.0k"), std::string::npos) << line;
  EXPECT_NE(line.find("loss 0.123"), std::string::npos) << line;
  EXPECT_NE(line.find("eta"), std::string::npos) << line;
}

TEST(ProgressTest, Formatting) {
  EXPECT_EQ(FormatDuration(5), "5s");
  EXPECT_EQ(FormatDuration(125), "2m05s");
  EXPECT_EQ(FormatDuration(3720), "1h02m");
  EXPECT_EQ(FormatCount(999), "999");
  EXPECT_EQ(FormatCount(12345), "12.3k");
  EXPECT_EQ(FormatCount(4560000), "4.56M");
}

}  // namespace
}  // namespace afb
