#include <terrain/TileGrid.h>

#include <gtest/gtest.h>

using terrain::TileGrid;
using terrain::TileKey;

TEST(TileGrid, LevelsReachASingleRootTile) {
  EXPECT_EQ(TileGrid::levelsFor(257, 257, 256), 1);
  EXPECT_EQ(TileGrid::levelsFor(258, 257, 256), 2);
  EXPECT_EQ(TileGrid::levelsFor(1201, 1201, 256), 4);   // 1200 cells -> 2048
  EXPECT_EQ(TileGrid::levelsFor(2401, 1201, 256), 5);   // 2400 cells -> 4096
  EXPECT_EQ(TileGrid::levelsFor(32769, 32769, 256), 8); // 32768 = 256 * 2^7
}

TEST(TileGrid, CountsSamplesAndTilesThatCoverTheData) {
  const TileGrid g{256, TileGrid::levelsFor(2401, 1201, 256), 2401, 1201};
  ASSERT_EQ(g.levels, 5);
  EXPECT_EQ(g.samplesX(4), 2401);
  EXPECT_EQ(g.samplesY(4), 1201);
  EXPECT_EQ(g.tilesX(4), 10); // 2400 / 256 = 9.4
  EXPECT_EQ(g.tilesY(4), 5);
  EXPECT_EQ(g.samplesX(0), 151); // ceil(2400 / 16) + 1
  EXPECT_EQ(g.tilesX(0), 1);
  EXPECT_EQ(g.tileCount(), 1 + 2 + 6 + 15 + 50);
}

TEST(TileGrid, ValidSamplesEndOnTheFirstSampleAtOrPastTheDataEdge) {
  const TileGrid g{256, 5, 2401, 1201};
  const TileKey lastLeaf{4, 9, 4};
  EXPECT_EQ(g.validX(lastLeaf), 2401 - 9 * 256);
  EXPECT_EQ(g.validY(lastLeaf), 1201 - 4 * 256);
  EXPECT_EQ(g.validX(TileKey{4, 0, 0}), 257);
  // Root: step 16, 151 samples, the last at leaf 2400 exactly.
  EXPECT_EQ(g.validX(TileKey{0, 0, 0}), 151);
  EXPECT_FALSE(g.contains(TileKey{4, 10, 0}));
  EXPECT_FALSE(g.contains(TileKey{5, 0, 0}));
  EXPECT_FALSE(g.contains(TileKey{0, -1, 0}));
}

TEST(TileGrid, MortonCodeInterleavesBits) {
  EXPECT_EQ(terrain::mortonCode(0, 0), 0u);
  EXPECT_EQ(terrain::mortonCode(1, 0), 1u);
  EXPECT_EQ(terrain::mortonCode(0, 1), 2u);
  EXPECT_EQ(terrain::mortonCode(3, 3), 15u);
  EXPECT_EQ(terrain::mortonCode(0xffffffffu, 0), 0x5555555555555555ull);
}

TEST(TileGrid, KeysRoundTripThroughTheirCodes) {
  for (const TileKey k : {TileKey{0, 0, 0}, TileKey{3, 5, 7}, TileKey{7, 127, 0}, TileKey{27, (1 << 28) - 1, 1},
                          TileKey{255, 0, (1 << 28) - 1}}) {
    EXPECT_EQ(TileKey::fromCode(k.code()), k) << k.str();
  }
  EXPECT_NE((TileKey{1, 0, 1}.code()), (TileKey{1, 1, 0}.code()));
}
