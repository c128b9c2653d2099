#include <terrain/Process.h>

#include <gtest/gtest.h>

using terrain::parseBytes;
using terrain::parseByteSize;

TEST(ByteSizeTest, AcceptsTheUsualSpellings) {
  EXPECT_EQ(parseBytes("512M"), 512ull << 20);
  EXPECT_EQ(parseBytes("512m"), 512ull << 20);
  EXPECT_EQ(parseBytes("512MB"), 512ull << 20);
  EXPECT_EQ(parseBytes("512MiB"), 512ull << 20);
  EXPECT_EQ(parseBytes("2GB"), 2ull << 30);
  EXPECT_EQ(parseBytes("1.5G"), 3ull << 29);
  EXPECT_EQ(parseBytes("64 K"), 64ull << 10);
  EXPECT_EQ(parseBytes("1T"), 1ull << 40);
  EXPECT_EQ(parseBytes("1048576"), 1048576u);
}

TEST(ByteSizeTest, RefusesOverflowAndOddNumbers) {
  for (const char* bad : {"99999999999999G", "18446744073709551616", "inf", "nan", "0x100M", "1e3M", "-1", " 5M", "",
                          "M", "0.5", "1.5", "5Q", "5 MBs"}) {
    EXPECT_FALSE(parseBytes(bad).has_value()) << bad;
  }
  EXPECT_EQ(parseBytes("18446744073709551615"), 18446744073709551615ull);
  std::uint64_t v = 7;
  EXPECT_FALSE(parseByteSize("0", v)); // a budget of nothing
  EXPECT_EQ(v, 7u);
  EXPECT_TRUE(parseByteSize("1G", v));
  EXPECT_EQ(v, 1ull << 30);
}
