#include <terrain/GpuCachePolicy.h>

#include <gtest/gtest.h>

using terrain::GpuCachePolicy;
using terrain::TileKey;

TEST(GpuCachePolicyTest, EvictsLeastRecentlyDrawnFirstAndSparesThisFrame) {
  GpuCachePolicy p(100);
  p.insert({1, 0, 0}, 40, 1);
  p.insert({1, 1, 0}, 40, 2);
  p.touch({1, 0, 0}, 3); // now the most recently drawn
  auto room = p.roomFor(40, 4);
  ASSERT_TRUE(room.has_value());
  ASSERT_EQ(room->size(), 1u);
  EXPECT_EQ((*room)[0], (TileKey{1, 1, 0}));
  // Both drawn in the frame being prepared: nothing may go, so nothing fits.
  p.touch({1, 1, 0}, 4);
  p.touch({1, 0, 0}, 4);
  EXPECT_FALSE(p.roomFor(40, 4).has_value());
  EXPECT_TRUE(p.roomFor(20, 4).has_value()); // fits without evicting
}

TEST(GpuCachePolicyTest, CountsSharedBytesAndHoldsWhatWasInserted) {
  GpuCachePolicy p(1000);
  p.chargeShared(100);
  p.insert({2, 3, 1}, 50, 1);
  p.insert({2, 3, 1}, 60, 2); // a rebuild replaces
  EXPECT_EQ(p.bytes(), 160u);
  EXPECT_TRUE(p.holds({2, 3, 1}));
  EXPECT_EQ(p.held().size(), 1u);
  p.erase({2, 3, 1});
  EXPECT_EQ(p.bytes(), 100u);
  EXPECT_FALSE(p.holds({2, 3, 1}));
}

TEST(GpuCachePolicyTest, ShrinkingTheBudgetEvictsDownToIt) {
  GpuCachePolicy p(300);
  for (int i = 0; i < 3; ++i) {
    p.insert({1, i, 0}, 100, std::uint64_t(i) + 1);
  }
  p.setBudget(150);
  const auto v = p.overBudget(10);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0], (TileKey{1, 0, 0}));
  EXPECT_EQ(v[1], (TileKey{1, 1, 0}));
}

TEST(GpuCachePolicyTest, PinnedTilesAreNeverEvictedEvenAfterARebuild) {
  GpuCachePolicy p(100);
  p.pin({0, 0, 0});
  p.insert({0, 0, 0}, 40, 1); // the primed root, drawn long ago
  p.insert({1, 1, 0}, 40, 2);
  auto room = p.roomFor(40, 5);
  ASSERT_TRUE(room.has_value());
  EXPECT_EQ(*room, (std::vector<TileKey>{{1, 1, 0}})); // the older root stays
  p.erase({0, 0, 0});
  p.insert({0, 0, 0}, 40, 1); // rebuilt with its neighbours' normals: still pinned
  EXPECT_TRUE(p.pinned({0, 0, 0}));
  p.setBudget(40);
  EXPECT_EQ(p.overBudget(5), (std::vector<TileKey>{{1, 1, 0}}));
  p.erase({1, 1, 0});
  EXPECT_FALSE(p.roomFor(10, 5).has_value()) << "the pinned root fills the budget and may not go";
}
