#include <parallel/Decomposition.h>

#include <gtest/gtest.h>

#include <numeric>
#include <random>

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

TEST(DataRanges, AnItemBelongsToTheRangeHoldingTheMidpointOfItsCost) {
  const auto owners = parallel::assignToRanges({1, 10, 1}, parallel::equalRanges(2));
  ASSERT_TRUE(owners.ok()) << owners.error();
  EXPECT_EQ(*owners, (std::vector<int>{0, 1, 1})) << "the middle item's midpoint is 0.5: the second range";
  const auto even = parallel::assignToRanges({3, 3, 3, 3}, parallel::equalRanges(2));
  EXPECT_EQ(*even, (std::vector<int>{0, 0, 1, 1}));
  const auto skewed = parallel::assignToRanges({6, 1, 1}, {{0, 0.4}, {0.4, 1}});
  EXPECT_EQ(*skewed, (std::vector<int>{0, 1, 1})) << "item 0 covers [0, 0.75]: its midpoint 0.375 is in the first";
}

TEST(DataRanges, EveryItemHasExactlyOneOwnerInOrder) {
  std::mt19937_64 rng(9);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<std::int64_t> costs(rng() % 50);
    for (auto& c : costs) {
      c = std::int64_t(rng() % 4 == 0 ? 0 : rng() % 100000);
    }
    const int n = 1 + int(rng() % 8);
    const auto owners = parallel::assignToRanges(costs, parallel::equalRanges(n));
    ASSERT_TRUE(owners.ok()) << owners.error();
    ASSERT_EQ(owners->size(), costs.size());
    for (std::size_t i = 0; i < owners->size(); ++i) {
      EXPECT_GE((*owners)[i], 0);
      EXPECT_LT((*owners)[i], n);
      if (i > 0) {
        EXPECT_GE((*owners)[i], (*owners)[i - 1]) << "ranges follow the items' order";
      }
    }
  }
}

TEST(DataRanges, ZeroTotalCostSpreadsItemsByCount) {
  const auto owners = parallel::assignToRanges({0, 0, 0, 0, 0, 0}, parallel::equalRanges(3));
  ASSERT_TRUE(owners.ok()) << owners.error();
  EXPECT_EQ(*owners, (std::vector<int>{0, 0, 1, 1, 2, 2}));
  EXPECT_TRUE(parallel::assignToRanges({}, parallel::equalRanges(3))->empty());
}

TEST(DataRanges, TrailingZeroCostItemsGoToTheLastNonEmptyRange) {
  const auto owners = parallel::assignToRanges({5, 5, 0, 0}, {{0, 0.5}, {0.5, 1}, {1, 1}});
  ASSERT_TRUE(owners.ok()) << owners.error();
  EXPECT_EQ(*owners, (std::vector<int>{0, 1, 1, 1}));
}

TEST(DataRanges, MoreRangesThanItemsLeavesSomeEmpty) {
  const auto owners = parallel::assignToRanges({7, 7}, parallel::equalRanges(7));
  ASSERT_TRUE(owners.ok()) << owners.error();
  EXPECT_EQ(*owners, (std::vector<int>{1, 5}));
}

TEST(DataRanges, RefusesNegativeCostsAndRangesThatDoNotPartition) {
  EXPECT_FALSE(parallel::assignToRanges({1, -1}, parallel::equalRanges(2)).ok());
  EXPECT_FALSE(parallel::assignToRanges({1}, {}).ok());
  EXPECT_FALSE(parallel::assignToRanges({1}, {{0, 0.4}, {0.5, 1}}).ok());
  EXPECT_FALSE(parallel::assignToRanges({1}, {{0, 0.6}, {0.6, 0.9}}).ok());
  EXPECT_FALSE(parallel::assignToRanges({1}, {{0.1, 1}}).ok());
  EXPECT_FALSE(parallel::assignToRanges({1}, {{0, 0.7}, {0.7, 0.5}, {0.5, 1}}).ok());
}
