#include <parallel/Decomposition.h>

#include <gtest/gtest.h>

#include <numeric>

using parallel::DataRange;

TEST(VerticalStrips, CoverTheWidthExactlyOnceWithWidthsWithinOnePixel) {
  for (const int width : {1, 2, 7, 640, 1280, 1281}) {
    for (int n = 1; n <= 9; ++n) {
      const auto strips = parallel::verticalStrips(width, 33, n);
      ASSERT_EQ(int(strips.size()), n);
      int x = 0;
      int narrowest = width;
      int widest = 0;
      for (const auto& s : strips) {
        EXPECT_EQ(s.x0, x);
        EXPECT_EQ(s.y0, 0);
        EXPECT_EQ(s.y1, 33);
        narrowest = std::min(narrowest, s.x1 - s.x0);
        widest = std::max(widest, s.x1 - s.x0);
        x = s.x1;
      }
      EXPECT_EQ(x, width) << width << " / " << n;
      EXPECT_LE(widest - narrowest, 1) << width << " / " << n;
    }
  }
  EXPECT_TRUE(parallel::verticalStrips(10, 10, 0).empty());
}

TEST(VerticalStrips, FollowGivenSplitPoints) {
  const auto strips = parallel::verticalStrips(100, 20, std::vector<int>{10, 10, 70});
  ASSERT_TRUE(strips.ok()) << strips.error();
  ASSERT_EQ(strips->size(), 4U);
  EXPECT_EQ((*strips)[0].x1, 10);
  EXPECT_TRUE((*strips)[1].empty());
  EXPECT_EQ((*strips)[2].x0, 10);
  EXPECT_EQ((*strips)[3].x0, 70);
  EXPECT_EQ((*strips)[3].x1, 100);
  EXPECT_FALSE(parallel::verticalStrips(100, 20, std::vector<int>{50, 40}).ok());
  EXPECT_FALSE(parallel::verticalStrips(100, 20, std::vector<int>{101}).ok());
  EXPECT_FALSE(parallel::verticalStrips(100, 20, std::vector<int>{-1}).ok());
}

TEST(DataRanges, EqualRangesPartitionTheUnitInterval) {
  for (int n = 1; n <= 7; ++n) {
    const auto ranges = parallel::equalRanges(n);
    ASSERT_EQ(int(ranges.size()), n);
    EXPECT_EQ(ranges.front().begin, 0.0);
    EXPECT_EQ(ranges.back().end, 1.0);
    for (std::size_t i = 0; i + 1 < ranges.size(); ++i) {
      EXPECT_EQ(ranges[i].end, ranges[i + 1].begin);
    }
  }
}
