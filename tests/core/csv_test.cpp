#include "aeroasis/core/csv.hpp"

#include <gtest/gtest.h>

namespace aeroasis {
namespace {

TEST(Csv, SplitsQuotedCellsAndTrimsUnquotedOnes) {
  const auto cells = SplitCsvLine(R"( a.jpg , "b, ""c""",, " d ",7)");
  ASSERT_TRUE(cells) << cells.error().message;
  EXPECT_EQ(*cells, (std::vector<std::string>{"a.jpg", "b, \"c\"", "", " d ", "7"}));
  EXPECT_EQ(*SplitCsvLine("x,y\r"), (std::vector<std::string>{"x", "y"}));  // a CRLF file's line
}

TEST(Csv, RejectsAnUnterminatedQuotedCell) {
  const auto cells = SplitCsvLine(R"(a,"b,c)");
  ASSERT_FALSE(cells);
  EXPECT_NE(cells.error().message.find("unterminated"), std::string::npos);
}

}  // namespace
}  // namespace aeroasis
