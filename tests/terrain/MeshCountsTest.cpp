// MeshCounts: what a tile's adaptive meshes draw per band, and the estimate
// for a tile nobody has loaded yet.

#include <terrain/MeshCounts.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using namespace terrain;

namespace {

// Counts falling from `first` by `step` a band, never below the 10 of the coarsest mesh.
rtin::BandTriangles falling(std::uint32_t first, std::uint32_t step) {
  rtin::BandTriangles t{};
  for (int b = 0; b < rtin::kBands; ++b) {
    t[std::size_t(b)] = std::max<std::uint32_t>(10, first - std::min(first, step * std::uint32_t(b)));
  }
  return t;
}

} // namespace

TEST(MeshCounts, AKnownTileCostsItsBandsCount) {
  MeshCounts m;
  const TileKey k{3, 2, 5};
  m.record(k, 9216, falling(9000, 400));
  ASSERT_NE(m.find(k), nullptr);
  EXPECT_EQ(m.triangles(k, 9216, 0.0), 9000);
  EXPECT_EQ(m.triangles(k, 9216, rtin::bandTolerance(3)), 9000 - 3 * 400);
  EXPECT_EQ(m.triangles(k, 9216, std::nextafter(rtin::bandTolerance(3), 0.0)), 9000 - 2 * 400);
  EXPECT_EQ(m.triangles(k, 9216, 1e300), 10);
  // A tile's counts do not change: a second record (counted here again) keeps the first.
  m.record(k, 9216, falling(100, 1));
  EXPECT_EQ(m.triangles(k, 9216, 0.0), 9000);
  EXPECT_EQ(m.size(), 1u);
}

TEST(MeshCounts, AnUnknownTileCostsItsFullGridTimesItsLevelsMeanRatio) {
  MeshCounts m;
  EXPECT_EQ(m.triangles({2, 0, 0}, 9216, 1.0), 9216) << "nothing known: the full grid";
  m.record({2, 0, 0}, 1000, falling(1000, 40)); // ratio 1.0 at band 0, 0.6 at band 10
  m.record({2, 1, 0}, 1000, falling(500, 20));  // 0.5, 0.3
  EXPECT_EQ(m.triangles({2, 3, 3}, 2000, 0.0), 1500);
  EXPECT_EQ(m.triangles({2, 3, 3}, 2000, rtin::bandTolerance(10)), 900);
  EXPECT_EQ(m.triangles({3, 0, 0}, 2000, 0.0), 2000) << "another level: its own ratios (none yet)";
}

TEST(MeshCounts, TakeNewDrainsTheLocalRecordsInOrderWhenQueueing) {
  MeshCounts m;
  m.record({1, 0, 0}, 100, falling(90, 1));
  EXPECT_TRUE(m.takeNew().empty()) << "no queue unless a report wants one";
  m.setQueueing(true);
  m.record({1, 1, 0}, 100, falling(80, 1));
  m.record({1, 0, 1}, 100, falling(85, 1));
  m.record({1, 0, 0}, 100, falling(90, 1));        // counted here already: no new record
  m.record({1, 1, 1}, 0, falling(80, 1));          // no full grid: not a tile
  m.record({1, 2, 2}, 100, falling(70, 1), false); // another rank's: never reported again
  const auto first = m.takeNew(1);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].key, (TileKey{1, 1, 0}));
  EXPECT_EQ(first[0].triangles[0], 80u);
  const auto rest = m.takeNew();
  ASSERT_EQ(rest.size(), 1u) << "what did not fit stays queued";
  EXPECT_EQ(rest[0].key, (TileKey{1, 0, 1}));
  EXPECT_TRUE(m.takeNew().empty());
  EXPECT_EQ(m.size(), 4u);
}

TEST(MeshCounts, ARanksOwnCountReplacesAReportedOne) {
  MeshCounts m;
  m.record({2, 0, 0}, 1000, falling(900, 10), false);
  EXPECT_FALSE(m.countedHere({2, 0, 0}));
  m.record({2, 0, 0}, 1000, falling(500, 10), false); // a second report: the first stands
  EXPECT_EQ(m.triangles({2, 0, 0}, 1000, 0.0), 900);
  m.record({2, 0, 0}, 1000, falling(600, 10)); // counted here: replaces it, and the level's ratio
  EXPECT_TRUE(m.countedHere({2, 0, 0}));
  EXPECT_EQ(m.triangles({2, 0, 0}, 1000, 0.0), 600);
  EXPECT_EQ(m.triangles({2, 5, 5}, 1000, 0.0), 600) << "the level's mean ratio is the replacing record's";
}

TEST(MeshCounts, EdgeTilesCostTheirFullGridAndMustReportIt) {
  TileGrid g;
  g.width = 100; // 64-cell tiles: one whole leaf tile across and an edge one
  g.height = 65;
  g.tileSize = 64;
  g.levels = 1;
  MeshCounts m(g);
  const TileKey whole{0, 0, 0}, edge{0, 1, 0};
  m.record(whole, 9216, falling(4000, 100));
  EXPECT_EQ(m.triangles(edge, 5000, 1.0), 5000) << "an unknown edge tile draws its full grid";
  EXPECT_FALSE(m.plausible(edge, 5000, falling(4000, 100))) << "an edge tile is never simplified";
  rtin::BandTriangles full{};
  full.fill(5000);
  EXPECT_TRUE(m.plausible(edge, 5000, full));
}

TEST(MeshCounts, PlausibleCountsFallWithTheToleranceWithinTheFullGrid) {
  const MeshCounts m;
  const TileKey k{0, 0, 0};
  EXPECT_TRUE(m.plausible(k, 9216, falling(9216, 300)));
  EXPECT_FALSE(m.plausible(k, 9000, falling(9216, 300))) << "more than the full grid";
  rtin::BandTriangles rising = falling(9000, 300);
  rising[7] = rising[6] + 1;
  EXPECT_FALSE(m.plausible(k, 9216, rising));
  rtin::BandTriangles tiny = falling(9000, 300);
  tiny.back() = 9;
  EXPECT_FALSE(m.plausible(k, 9216, tiny)) << "fewer than two triangles and their skirt";
}
