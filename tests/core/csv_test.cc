#include "core/csv.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace afb {
namespace {

std::vector<std::string> Split(const std::string& row) {
  std::vector<std::string> f;
  EXPECT_TRUE(SplitCsvRow(row, &f)) << row;
  return f;
}

TEST(CsvTest, PlainFieldsAreWrittenAsTheyAre) {
  EXPECT_EQ(CsvField("AF-Guide[SAC]"), "AF-Guide[SAC]");
  EXPECT_EQ(CsvField("maze2d-large (AFDT): dataset"), "maze2d-large (AFDT): dataset");
  EXPECT_EQ(CsvField(""), "");
}

TEST(CsvTest, CommasQuotesAndLineBreaksAreQuoted) {
  EXPECT_EQ(CsvField("a,b"), "\"a,b\"");
  EXPECT_EQ(CsvField("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(CsvField("two\nlines"), "\"two\nlines\"");
}

TEST(CsvTest, SplitReadsBackWhatCsvFieldWrote) {
  const std::vector<std::string> fields = {"maze2d-large (AFDT, return-to-go target 33): dataset",
                                           "0",
                                           "",
                                           "say \"hi\", twice",
                                           "x,y",
                                           ""};
  std::string row;
  for (size_t i = 0; i < fields.size(); ++i) row += (i ? "," : "") + CsvField(fields[i]);
  EXPECT_EQ(Split(row), fields);
}

TEST(CsvTest, SplitKeepsEmptyFieldsAtEitherEnd) {
  EXPECT_EQ(Split(""), std::vector<std::string>{""});
  EXPECT_EQ(Split(",a,"), (std::vector<std::string>{"", "a", ""}));
  EXPECT_EQ(Split("AF-Guide,0,800,0.4,10.2,,"),
            (std::vector<std::string>{"AF-Guide", "0", "800", "0.4", "10.2", "", ""}));
}

TEST(CsvTest, SplitRefusesAnOpenQuoteOrTextAfterAClosingOne) {
  std::vector<std::string> f;
  EXPECT_FALSE(SplitCsvRow("\"not closed,1,2", &f));
  EXPECT_FALSE(SplitCsvRow("\"closed\"x,1", &f));
  EXPECT_TRUE(SplitCsvRow("\"closed\",1", &f));
  EXPECT_EQ(f, (std::vector<std::string>{"closed", "1"}));
}

}  // namespace
}  // namespace afb
