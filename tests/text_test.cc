#include "core/text.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <limits>
#include <string>

namespace ortholab {
namespace {

TEST(TextTest, TrimDropsWhitespaceAtBothEnds) {
  EXPECT_EQ(Trim(" \ta b\t "), "a b");
  EXPECT_EQ(Trim("x\r\n"), "x");
  EXPECT_EQ(Trim("\n a\nb \r"), "a\nb");  // inner newlines stay
  EXPECT_EQ(Trim(" \t\r\n"), "");
  EXPECT_EQ(Trim(""), "");
}

TEST(TextTest, FormatNumberGivesPrintfDigitsOrTheShortestRoundTrip) {
  EXPECT_EQ(FormatNumber(0.1 + 0.2, kShortestDigits), "0.30000000000000004");
  EXPECT_EQ(FormatNumber(0.3, kShortestDigits), "0.3");
  EXPECT_EQ(FormatNumber(1e-5, kShortestDigits), "1e-05");
  EXPECT_EQ(FormatNumber(2500, kShortestDigits), "2500");
  EXPECT_EQ(FormatNumber(0.1 + 0.2, kMessageDigits), "0.3");
  EXPECT_EQ(FormatNumber(3.14159265, kTableDigits), "3.142");
  EXPECT_EQ(FormatNumber(123456.0, kTableDigits), "1.235e+05");
  EXPECT_EQ(FormatNumber(0.1, 17), "0.10000000000000001");
  // Every shortest text reads back as the same double.
  for (double v : {0.1, 1.0 / 3.0, 6.02214076e23, -4.9e-324, 1e300}) {
    EXPECT_EQ(std::strtod(FormatNumber(v, kShortestDigits).c_str(), nullptr), v)
        << v;
  }
  EXPECT_EQ(FormatNumber(std::numeric_limits<double>::infinity(), 6), "inf");
  EXPECT_EQ(
      FormatNumber(-std::numeric_limits<double>::infinity(), kShortestDigits),
      "-inf");
}

TEST(TextTest, FormatColumnsPadsToTheWidestCellWithoutTrailingSpaces) {
  EXPECT_EQ(FormatColumns({{"kd", "number", "N/m"}, {"period_s", "n", ""}}),
            "kd        number  N/m\n"
            "period_s  n\n");
  EXPECT_EQ(FormatColumns({{"a", "b"}, {"ccc"}}, "  "), "  a    b\n  ccc\n");
  EXPECT_EQ(FormatColumns({}), "");
}

}  // namespace
}  // namespace ortholab
