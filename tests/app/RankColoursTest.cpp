// The viewer's rank colours without a parallel run: every tile or part of
// a tile is tinted by exactly one rank, the ranks' triangles add up to the
// set's, and sort-first tints by the strips the balancer split.

#include <app/RankColours.h>

#include <gtest/gtest.h>

#include <numeric>
#include <vector>

namespace {

// A row of `n` tiles across a 640x480 viewport, each with its own cost.
std::vector<terrain::RenderTile> rowOfTiles(int n) {
  std::vector<terrain::RenderTile> tiles;
  for (int i = 0; i < n; ++i) {
    terrain::RenderTile t;
    t.key = {3, i, 0};
    t.triangles = 1000 + 500 * (i % 7);
    t.rect = {640 * i / n, 100, 640 * (i + 1) / n, 380};
    t.area = double(t.rect.area());
    tiles.push_back(t);
  }
  return tiles;
}

class RankColoursAtRanks : public ::testing::TestWithParam<int> {};

TEST_P(RankColoursAtRanks, SortLastTintsEveryPartOfEveryTileByOneRank) {
  const int ranks = GetParam();
  const auto tiles = rowOfTiles(23);
  for (const char* name : {"static", "lod-aware"}) {
    auto balancer = loadbalance::makeBalancer(name).value();
    const app::RankColourPreview p =
        app::previewRankColours(tiles, parallel::Mode::SortLast, *balancer, ranks, 16, 640, 480);
    ASSERT_EQ(p.triangles.size(), std::size_t(ranks)) << name;
    const double total = std::accumulate(tiles.begin(), tiles.end(), 0.0, [](double s, const terrain::RenderTile& t) {
      return s + double(t.triangles);
    });
    EXPECT_NEAR(std::accumulate(p.triangles.begin(), p.triangles.end(), 0.0), total, 1e-6 * total) << name;
    ASSERT_EQ(p.tints.perTile.size(), tiles.size());
    ASSERT_EQ(p.tints.cuts.size(), tiles.size());
    EXPECT_EQ(p.tints.parts, 16);
    for (std::size_t i = 0; i < tiles.size(); ++i) {
      // Whole: one rank; cut: its runs end at the last unit, ranks rising.
      if (p.tints.perTile[i] >= 0) {
        EXPECT_TRUE(p.tints.cuts[i].empty()) << name << " tile " << i;
        EXPECT_LT(p.tints.perTile[i], ranks);
      } else {
        ASSERT_GE(p.tints.cuts[i].size(), 2u) << name << " tile " << i << ": neither whole nor cut";
        EXPECT_EQ(p.tints.cuts[i].back().end, 16) << name << " tile " << i;
        for (std::size_t r = 1; r < p.tints.cuts[i].size(); ++r) {
          EXPECT_GT(p.tints.cuts[i][r].end, p.tints.cuts[i][r - 1].end);
          EXPECT_GT(p.tints.cuts[i][r].tint, p.tints.cuts[i][r - 1].tint);
        }
      }
    }
  }
}

TEST_P(RankColoursAtRanks, SortFirstTintsByTheStripsTheBalancerSplit) {
  const int ranks = GetParam();
  auto balancer = loadbalance::makeBalancer("lod-aware").value();
  const app::RankColourPreview p =
      app::previewRankColours(rowOfTiles(23), parallel::Mode::SortFirst, *balancer, ranks, 16, 640, 480);
  ASSERT_EQ(p.tints.strips.size(), std::size_t(ranks) + 1);
  EXPECT_EQ(p.tints.strips.front(), 0);
  EXPECT_EQ(p.tints.strips.back(), 640);
  EXPECT_TRUE(std::is_sorted(p.tints.strips.begin(), p.tints.strips.end()));
  EXPECT_TRUE(p.tints.perTile.empty());
}

INSTANTIATE_TEST_SUITE_P(OddAndEvenRankCounts, RankColoursAtRanks, ::testing::Values(1, 2, 3, 5, 8));

} // namespace
