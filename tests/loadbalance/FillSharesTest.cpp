#include <loadbalance/FillShares.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using loadbalance::FillShares;

TEST(FillShares, ATileIsPricedByTheShareOfItsRectangleItLastFilled) {
  FillShares s;
  EXPECT_DOUBLE_EQ(s.estimate(7, 1000), 1000); // nothing drawn yet: the whole rectangle
  ASSERT_TRUE(s.record(7, 250, 1000));
  EXPECT_DOUBLE_EQ(s.estimate(7, 1400), 350); // the rectangle grew, the share holds
  EXPECT_DOUBLE_EQ(s.estimate(7, 800), 200);
  ASSERT_TRUE(s.record(7, 900, 1000)); // the latest drawing replaces the earlier
  EXPECT_DOUBLE_EQ(s.estimate(7, 1000), 900);
  EXPECT_EQ(s.size(), 1u);
}

TEST(FillShares, ARectangleThatJumpsChangesTheFillOnlyAsFarAsItCan) {
  FillShares s;
  ASSERT_TRUE(s.record(7, 3000, 10000));
  // The tile reached the near plane: its rectangle is the whole viewport.
  EXPECT_DOUBLE_EQ(s.estimate(7, 1310720), 3000 * FillShares::kMaxChange);
  EXPECT_DOUBLE_EQ(s.estimate(7, 5000), 3000 / FillShares::kMaxChange); // half the rectangle: 1.5x less
  EXPECT_DOUBLE_EQ(s.estimate(7, 10), 10); // nearly off screen: no more than its rectangle now
}

TEST(FillShares, ATileNotYetDrawnCostsTheMeanShare) {
  FillShares s;
  ASSERT_TRUE(s.record(1, 100, 1000)); // 0.1
  ASSERT_TRUE(s.record(2, 500, 1000)); // 0.5
  EXPECT_DOUBLE_EQ(s.meanShare(), 0.3);
  EXPECT_DOUBLE_EQ(s.estimate(3, 1000), 300);
  ASSERT_TRUE(s.record(2, 300, 1000)); // 0.3 replaces 0.5 in the mean
  EXPECT_DOUBLE_EQ(s.meanShare(), 0.2);
  ASSERT_TRUE(s.record(4, 0, 10)); // a hidden tile fills nothing
  EXPECT_DOUBLE_EQ(s.estimate(4, 1e6), 0);
  EXPECT_DOUBLE_EQ(s.estimate(3, 0), 0);
}

TEST(FillShares, ReportsNoDrawingCouldGiveAreRefused) {
  FillShares s;
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(s.record(1, 10, 0));    // no rectangle
  EXPECT_FALSE(s.record(1, 10, -5));   // a negative one
  EXPECT_FALSE(s.record(1, -1, 100));  // negative fragments
  EXPECT_FALSE(s.record(1, nan, 100)); // not a number
  EXPECT_FALSE(s.record(1, inf, 100));
  EXPECT_FALSE(s.record(1, 10, nan));
  EXPECT_FALSE(s.record(1, 100 * FillShares::kMaxShare + 1, 100)); // more overdraw than a tile's folds make
  EXPECT_TRUE(s.record(1, 100 * FillShares::kMaxShare, 100));
  EXPECT_EQ(s.size(), 1u);
  EXPECT_TRUE(std::isfinite(s.meanShare()));
}
