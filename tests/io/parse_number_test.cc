// Strict whole-string number parsing (dfslam/io/parse_number.h), used by settings, data files
// and every tool's command line.
#include "dfslam/io/parse_number.h"

#include <cstdint>
#include <string>

#include <gtest/gtest.h>

namespace dfslam {
namespace {

TEST(ParseNumberTest, AcceptsWholeNumbersWithOptionalSign) {
  double d = 0.0;
  EXPECT_TRUE(ParseDouble("1.5", &d));
  EXPECT_EQ(d, 1.5);
  EXPECT_TRUE(ParseDouble("+2.5e-3", &d));
  EXPECT_EQ(d, 2.5e-3);
  EXPECT_TRUE(ParseDouble("-7", &d));
  EXPECT_EQ(d, -7.0);
  int64_t l = 0;
  EXPECT_TRUE(ParseInt64("+9007199254740993", &l));
  EXPECT_EQ(l, INT64_C(9007199254740993));
  EXPECT_TRUE(ParseInt64("-12", &l));
  EXPECT_EQ(l, -12);
  int i = 0;
  EXPECT_TRUE(ParseInt("2147483647", &i));
  EXPECT_EQ(i, 2147483647);
  EXPECT_TRUE(ParseInt("-2147483648", &i));
  EXPECT_EQ(i, INT32_MIN);
}

TEST(ParseNumberTest, RefusesPartialEmptyDoubleSignedAndOutOfRangeText) {
  for (const std::string bad : {"", "+", "-", "+-5", "++5", "-+5", " 5", "5 ", "12abc", "1,5",
                                "0x10", "nan", "inf", "1e400"}) {
    double d = 42.0;
    EXPECT_FALSE(ParseDouble(bad, &d)) << "'" << bad << "'";
    EXPECT_EQ(d, 42.0) << "value changed on failure for '" << bad << "'";
  }
  for (const std::string bad : {"", "+", "+-5", "++5", " 5", "5.0", "1e3", "12abc",
                                "99999999999999999999"}) {
    int64_t l = 42;
    EXPECT_FALSE(ParseInt64(bad, &l)) << "'" << bad << "'";
    EXPECT_EQ(l, 42) << "'" << bad << "'";
  }
  int i = 42;
  EXPECT_FALSE(ParseInt("2147483648", &i));
  EXPECT_FALSE(ParseInt("-2147483649", &i));
  EXPECT_FALSE(ParseInt("+-0", &i));
  EXPECT_EQ(i, 42);
}

}  // namespace
}  // namespace dfslam
