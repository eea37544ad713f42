#include "core/text.h"

#include <gtest/gtest.h>

namespace ortholab {
namespace {

TEST(TextTest, TrimDropsSpacesAndTabsAtBothEnds) {
  EXPECT_EQ(Trim(" \ta b\t "), "a b");
  EXPECT_EQ(Trim(" \t"), "");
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
