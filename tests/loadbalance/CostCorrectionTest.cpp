#include <loadbalance/CostCorrection.h>

#include <terrain/TileGrid.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

using loadbalance::CostCorrection;
using loadbalance::Frame;
using loadbalance::RankReport;
using loadbalance::Tile;

namespace {

// A sort-last frame of tiles with these keys, 1000 triangles each.
Frame ranges(const std::vector<std::uint64_t>& keys) {
  Frame f;
  f.length = int(keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) {
    Tile t;
    t.key = keys[i];
    t.triangles = 1000;
    t.begin = int(i);
    t.end = int(i) + 1;
    f.tiles.push_back(t);
  }
  return f;
}

std::vector<RankReport> drew(const std::vector<double>& ms) {
  std::vector<RankReport> r(ms.size());
  for (std::size_t k = 0; k < ms.size(); ++k) {
    r[k].drawMs = ms[k];
  }
  return r;
}

// One frame: split `f` at `bounds`, the ranks measuring `ms`.
void frame(CostCorrection& c, const Frame& f, const std::vector<int>& bounds, const std::vector<double>& ms) {
  const Frame costed = c.corrected(f);
  c.remember(costed, bounds, loadbalance::partsOf(costed, bounds, 1.0, 0.0));
  c.learn(drew(ms));
}

} // namespace

TEST(CostCorrection, ARangeSlowerThanPredictedMakesItsTilesDearerAndTheOthersCheaper) {
  CostCorrection c(0.5);
  const Frame f = ranges({1, 2, 3, 4});
  // Equal predictions; rank 0 took 3x rank 1: against the frame's ratio
  // (their geometric mean), rank 0's tiles are sqrt(3)x dear, rank 1's
  // 1 / sqrt(3)x; half way (damping 0.5).
  frame(c, f, {0, 2, 4}, {30, 10});
  EXPECT_NEAR(c.tileFactor(1), std::pow(3.0, 0.25), 1e-12);
  EXPECT_NEAR(c.tileFactor(2), std::pow(3.0, 0.25), 1e-12);
  EXPECT_NEAR(c.tileFactor(3), std::pow(3.0, -0.25), 1e-12);
  EXPECT_DOUBLE_EQ(c.tileFactor(9), 1.0) << "never drawn";
  const Frame corrected = c.corrected(f);
  EXPECT_NEAR(corrected.tiles[0].triangles, 1000 * std::pow(3.0, 0.25), 1e-9);
  EXPECT_TRUE(corrected.ranks.empty()) << "the reports are not copied";
  // The same times again, now against the corrected prediction: the
  // factors keep moving towards what the times say (3:1), never past it.
  for (int i = 0; i < 30; ++i) {
    frame(c, f, {0, 2, 4}, {30, 10});
  }
  EXPECT_NEAR(c.tileFactor(1) / c.tileFactor(3), 3.0, 1e-3);
  // Nor do the factors drift as a whole: what a frame's tiles learn,
  // weighted by their (corrected) costs, sums to nothing, whatever the times.
  for (int i = 0; i < 20; ++i) {
    const std::vector<int> bounds{0, 1 + i % 3, 4};
    const Frame costed = c.corrected(f);
    std::vector<double> before;
    for (const std::uint64_t k : {1, 2, 3, 4}) {
      before.push_back(std::log(c.tileFactor(k)));
    }
    frame(c, f, bounds, {10.0 + i % 7, 20.0 - i % 5});
    double moved = 0, total = 0;
    for (std::size_t t = 0; t < 4; ++t) {
      moved += costed.tiles[t].triangles * (std::log(c.tileFactor(t + 1)) - before[t]);
      total += costed.tiles[t].triangles;
    }
    EXPECT_NEAR(moved / total, 0.0, 1e-12) << "frame " << i;
  }
}

TEST(CostCorrection, ATileAcrossStripsTakesTheirMeanAndColumnsLearnTheirStrip) {
  // Sort-first: 100 columns; tile 1 on 0..60, tile 2 on 40..100.
  Frame f;
  f.length = 100;
  f.columns = true;
  Tile a, b;
  a.key = 1;
  a.triangles = 1000;
  a.begin = 0;
  a.end = 60;
  b.key = 2;
  b.triangles = 1000;
  b.begin = 40;
  b.end = 100;
  f.tiles = {a, b};
  CostCorrection c(0.0); // follow the last frame alone
  // Both strips predicted 2000 (each meets both tiles, whole); strip 0 took 3x strip 1.
  frame(c, f, {0, 50, 100}, {30, 10});
  EXPECT_NEAR(c.columnFactor(10), std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(c.columnFactor(49), std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(c.columnFactor(50), 1 / std::sqrt(3.0), 1e-12);
  EXPECT_DOUBLE_EQ(c.columnFactor(100), 1.0) << "beyond the viewport";
  const Frame corrected = c.corrected(f);
  // Tile 1: 50 columns at sqrt(3), 10 at 1 / sqrt(3): the geometric mean over its columns.
  EXPECT_NEAR(corrected.tiles[0].triangles, 1000 * std::pow(3.0, (50 * 0.5 - 10 * 0.5) / 60), 1e-9);
  // Another viewport: nothing measured for it.
  Frame wider = f;
  wider.length = 200;
  EXPECT_DOUBLE_EQ(c.corrected(wider).tiles[0].triangles, 1000);
}

TEST(CostCorrection, ARefinedTileStartsFromItsParentsFactor) {
  const terrain::TileKey parent{3, 2, 5};
  const terrain::TileKey child{4, 5, 10}, grandchild{5, 10, 21}, other{4, 0, 0};
  CostCorrection c(0.0);
  frame(c, ranges({parent.code(), other.code()}), {0, 1, 2}, {30, 10});
  EXPECT_NEAR(c.tileFactor(parent.code()), std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(c.tileFactor(child.code()), std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(c.tileFactor(grandchild.code()), std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(c.tileFactor(other.code()), 1 / std::sqrt(3.0), 1e-12);
  EXPECT_DOUBLE_EQ(c.tileFactor(terrain::TileKey{4, 6, 10}.code()), 1.0) << "its parent was never drawn";
}

TEST(CostCorrection, ReportsThatCannotBeATimeTeachNothing) {
  const Frame f = ranges({1, 2, 3, 4});
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (const std::vector<double>& bad :
       std::vector<std::vector<double>>{{nan, 10}, {inf, 10}, {-5, 10}, {0, 10}, {30}, {30, 10, 10}}) {
    CostCorrection c(0.5);
    frame(c, f, {0, 2, 4}, bad);
    EXPECT_DOUBLE_EQ(c.tileFactor(1), 1.0);
    EXPECT_DOUBLE_EQ(c.tileFactor(3), 1.0);
    EXPECT_EQ(c.tilesMeasured(), 0u);
  }
  // Reports with nothing remembered, or twice for one split, teach nothing more.
  CostCorrection c(0.0);
  c.learn(drew({30, 10}));
  EXPECT_EQ(c.tilesMeasured(), 0u);
  frame(c, f, {0, 2, 4}, {30, 10});
  const double once = c.tileFactor(1);
  c.learn(drew({300, 1}));
  EXPECT_DOUBLE_EQ(c.tileFactor(1), once);
  // A rank's ratio counts at most kMaxRatio either way, and a factor stays within kMaxFactor.
  CostCorrection wild(0.0);
  for (int i = 0; i < 10; ++i) {
    frame(wild, f, {0, 2, 4}, {1e6, 1e-3});
  }
  EXPECT_LE(wild.tileFactor(1), CostCorrection::kMaxFactor);
  EXPECT_GE(wild.tileFactor(3), 1 / CostCorrection::kMaxFactor);
  EXPECT_TRUE(std::isfinite(wild.corrected(f).tiles[0].triangles));
  // Finite figures too large to add up (another rank's report) teach nothing absurd.
  CostCorrection huge(0.5);
  frame(huge, f, {0, 2, 4}, {1.7e308, 1.7e308});
  EXPECT_DOUBLE_EQ(huge.tileFactor(1), 1.0) << "equal, however large";
  frame(huge, f, {0, 2, 4}, {1.7e308, 1e-300});
  EXPECT_TRUE(std::isfinite(huge.tileFactor(1)));
  EXPECT_LE(huge.tileFactor(1), CostCorrection::kMaxFactor);
}
