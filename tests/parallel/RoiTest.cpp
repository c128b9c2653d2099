#include <parallel/Roi.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

using parallel::BlockMask;
using parallel::BlockRect;
using parallel::EmptySat;
using parallel::largestHole;
using parallel::RoiBackoff;
using parallel::RoiOptions;
using parallel::RoiTracker;
using parallel::splitRegions;
using terrain::ScreenRect;

namespace {

constexpr double pi = 3.14159265358979323846;

BlockMask emptyMask(int cols, int rows) {
  return {cols, rows, std::vector<std::uint8_t>(std::size_t(cols) * std::size_t(rows), 0)};
}

void set(BlockMask& mask, int col, int row, bool occupied = true) {
  mask.occupied[std::size_t(row) * std::size_t(mask.cols) + std::size_t(col)] = occupied ? 1 : 0;
}

BlockMask fullMask(int cols, int rows) {
  BlockMask mask = emptyMask(cols, rows);
  std::fill(mask.occupied.begin(), mask.occupied.end(), std::uint8_t{1});
  return mask;
}

BlockMask randomMask(std::mt19937& rng, int cols, int rows, double density) {
  BlockMask mask = emptyMask(cols, rows);
  std::bernoulli_distribution occupied(density);
  for (auto& flag : mask.occupied) {
    flag = occupied(rng) ? 1 : 0;
  }
  return mask;
}

// A few filled ellipses: compact objects in a sort-last view.
BlockMask blobMask(std::mt19937& rng, int cols, int rows) {
  BlockMask mask = emptyMask(cols, rows);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int blobs = 1 + int(unit(rng) * 4);
  for (int b = 0; b < blobs; ++b) {
    const double cx = unit(rng) * cols;
    const double cy = unit(rng) * rows;
    const double rx = 0.5 + unit(rng) * 0.25 * cols;
    const double ry = 0.5 + unit(rng) * 0.25 * rows;
    for (int row = 0; row < rows; ++row) {
      for (int col = 0; col < cols; ++col) {
        const double dx = (col + 0.5 - cx) / rx;
        const double dy = (row + 0.5 - cy) / ry;
        if (dx * dx + dy * dy <= 1.0) {
          set(mask, col, row);
        }
      }
    }
  }
  return mask;
}

// Ground below a wavy horizon, sky above: the usual view of a terrain.
BlockMask terrainMask(std::mt19937& rng, int cols, int rows) {
  BlockMask mask = emptyMask(cols, rows);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double base = rows * (0.3 + 0.4 * unit(rng));
  const double amp1 = rows * 0.2 * unit(rng);
  const double amp2 = rows * 0.08 * unit(rng);
  const double f1 = 2 * pi * (0.5 + 2.0 * unit(rng)) / std::max(cols, 1);
  const double f2 = 2 * pi * (3.0 + 5.0 * unit(rng)) / std::max(cols, 1);
  const double p1 = 2 * pi * unit(rng);
  const double p2 = 2 * pi * unit(rng);
  for (int col = 0; col < cols; ++col) {
    const double horizon = base + amp1 * std::sin(f1 * col + p1) + amp2 * std::sin(f2 * col + p2);
    for (int row = 0; row < rows; ++row) {
      if (row >= horizon) {
        set(mask, col, row);
      }
    }
  }
  return mask;
}

// An annulus of blocks around the mask's centre.
BlockMask ringMask(int cols, int rows, double outer, double inner) {
  BlockMask mask = emptyMask(cols, rows);
  for (int row = 0; row < rows; ++row) {
    for (int col = 0; col < cols; ++col) {
      const double d = std::hypot(col + 0.5 - cols / 2.0, row + 0.5 - rows / 2.0);
      if (d <= outer && d >= inner) {
        set(mask, col, row);
      }
    }
  }
  return mask;
}

// Occupied in `outer`, except for `inner`.
BlockMask frameMask(int cols, int rows, const BlockRect& outer, const BlockRect& inner) {
  BlockMask mask = emptyMask(cols, rows);
  for (int row = outer.y0; row < outer.y1; ++row) {
    for (int col = outer.x0; col < outer.x1; ++col) {
      const bool hole = col >= inner.x0 && col < inner.x1 && row >= inner.y0 && row < inner.y1;
      set(mask, col, row, !hole);
    }
  }
  return mask;
}

BlockRect randomRect(std::mt19937& rng, int cols, int rows) {
  std::uniform_int_distribution<int> x(0, cols);
  std::uniform_int_distribution<int> y(0, rows);
  int x0 = x(rng), x1 = x(rng), y0 = y(rng), y1 = y(rng);
  return {std::min(x0, x1), std::min(y0, y1), std::max(x0, x1), std::max(y0, y1)};
}

int bruteEmpties(const BlockMask& mask, const BlockRect& r) {
  int count = 0;
  for (int row = r.y0; row < r.y1; ++row) {
    for (int col = r.x0; col < r.x1; ++col) {
      count += mask.at(col, row) ? 0 : 1;
    }
  }
  return count;
}

int bruteOccupied(const BlockMask& mask, const BlockRect& r) { return r.area() - bruteEmpties(mask, r); }

// The area of the largest empty rectangle inside `within`: for every bottom
// row, the heights of the empty columns above it, over every column span.
int bruteLargestHole(const BlockMask& mask, const BlockRect& within) {
  std::vector<int> height(std::size_t(std::max(mask.cols, 0)), 0);
  int best = 0;
  for (int row = within.y0; row < within.y1; ++row) {
    for (int col = within.x0; col < within.x1; ++col) {
      auto& h = height[std::size_t(col)];
      h = mask.at(col, row) ? 0 : h + 1;
    }
    for (int x0 = within.x0; x0 < within.x1; ++x0) {
      int h = height[std::size_t(x0)];
      for (int x1 = x0 + 1; x1 <= within.x1 && h > 0; ++x1) {
        h = std::min(h, height[std::size_t(x1 - 1)]);
        best = std::max(best, h * (x1 - x0));
      }
    }
  }
  return best;
}

std::string describe(const BlockRect& r) {
  return "[" + std::to_string(r.x0) + "," + std::to_string(r.x1) + ")x[" + std::to_string(r.y0) + "," +
         std::to_string(r.y1) + ")";
}

// Properties (1)-(3) of splitRegions: disjoint regions inside the mask, each
// the bounding box of its occupied blocks, together covering every occupied
// block, no more than maxRegions of them.
void expectValidRegions(const BlockMask& mask, const std::vector<BlockRect>& regions, int maxRegions,
                        const std::string& what) {
  EXPECT_LE(int(regions.size()), std::max(maxRegions, 1)) << what;
  std::vector<int> cover(mask.occupied.size(), 0);
  for (const BlockRect& r : regions) {
    ASSERT_FALSE(r.empty()) << what;
    ASSERT_TRUE(r.x0 >= 0 && r.y0 >= 0 && r.x1 <= mask.cols && r.y1 <= mask.rows) << what << describe(r);
    EXPECT_GT(bruteOccupied(mask, {r.x0, r.y0, r.x0 + 1, r.y1}), 0) << what << " left edge " << describe(r);
    EXPECT_GT(bruteOccupied(mask, {r.x1 - 1, r.y0, r.x1, r.y1}), 0) << what << " right edge " << describe(r);
    EXPECT_GT(bruteOccupied(mask, {r.x0, r.y0, r.x1, r.y0 + 1}), 0) << what << " top edge " << describe(r);
    EXPECT_GT(bruteOccupied(mask, {r.x0, r.y1 - 1, r.x1, r.y1}), 0) << what << " bottom edge " << describe(r);
    for (int row = r.y0; row < r.y1; ++row) {
      for (int col = r.x0; col < r.x1; ++col) {
        ++cover[std::size_t(row) * std::size_t(mask.cols) + std::size_t(col)];
      }
    }
  }
  int uncovered = 0;
  int overlapping = 0;
  for (std::size_t i = 0; i < cover.size(); ++i) {
    uncovered += mask.occupied[i] != 0 && cover[i] == 0 ? 1 : 0;
    overlapping += cover[i] > 1 ? 1 : 0;
  }
  EXPECT_EQ(uncovered, 0) << what;
  EXPECT_EQ(overlapping, 0) << what;
}

int totalArea(const std::vector<BlockRect>& regions) {
  int area = 0;
  for (const BlockRect& r : regions) {
    area += r.area();
  }
  return area;
}

BlockRect boundingBox(const BlockMask& mask) {
  BlockRect box{mask.cols, mask.rows, 0, 0};
  for (int row = 0; row < mask.rows; ++row) {
    for (int col = 0; col < mask.cols; ++col) {
      if (mask.at(col, row)) {
        box = {std::min(box.x0, col), std::min(box.y0, row), std::max(box.x1, col + 1), std::max(box.y1, row + 1)};
      }
    }
  }
  return box.empty() ? BlockRect{} : box;
}

struct Size {
  int cols;
  int rows;
};

// 1280x1024 and 1281x1025 viewports, a narrow sort-first strip, and odd ones.
const std::vector<Size> sizes{{80, 64}, {81, 65}, {13, 64}, {1, 1}, {7, 5}, {33, 17}, {64, 1}, {1, 64}};

BlockMask makeMask(const std::string& kind, std::mt19937& rng, Size size) {
  if (kind == "random5") {
    return randomMask(rng, size.cols, size.rows, 0.05);
  }
  if (kind == "random30") {
    return randomMask(rng, size.cols, size.rows, 0.3);
  }
  if (kind == "random70") {
    return randomMask(rng, size.cols, size.rows, 0.7);
  }
  if (kind == "random97") {
    return randomMask(rng, size.cols, size.rows, 0.97);
  }
  if (kind == "blobs") {
    return blobMask(rng, size.cols, size.rows);
  }
  if (kind == "terrain") {
    return terrainMask(rng, size.cols, size.rows);
  }
  if (kind == "ring") {
    const double outer = 0.5 * std::min(size.cols, size.rows);
    return ringMask(size.cols, size.rows, outer, 0.6 * outer);
  }
  if (kind == "full") {
    return fullMask(size.cols, size.rows);
  }
  return emptyMask(size.cols, size.rows);
}

class RoiSplitOn : public testing::TestWithParam<std::string> {};

} // namespace

TEST(RoiSat, CountsEmptyBlocksAndRunsLikeBruteForce) {
  std::mt19937 rng(11);
  for (const Size size : sizes) {
    for (const double density : {0.0, 0.2, 0.5, 0.9, 1.0}) {
      const BlockMask mask = randomMask(rng, size.cols, size.rows, density);
      const EmptySat sat(mask);
      EXPECT_EQ(sat.cols(), size.cols);
      EXPECT_EQ(sat.rows(), size.rows);
      for (int i = 0; i < 200; ++i) {
        const BlockRect r = randomRect(rng, size.cols, size.rows);
        ASSERT_EQ(sat.empties(r), bruteEmpties(mask, r)) << describe(r);
        ASSERT_EQ(sat.isEmpty(r), bruteEmpties(mask, r) == r.area()) << describe(r);
      }
      for (int row = 0; row < size.rows; ++row) {
        for (int col = 0; col < size.cols; ++col) {
          int right = 0;
          while (col + right < size.cols && !mask.at(col + right, row)) {
            ++right;
          }
          int down = 0;
          while (row + down < size.rows && !mask.at(col, row + down)) {
            ++down;
          }
          ASSERT_EQ(sat.emptyRight(col, row), right) << col << "," << row;
          ASSERT_EQ(sat.emptyDown(col, row), down) << col << "," << row;
        }
      }
    }
  }
}

TEST(RoiSat, CountsOnlyTheBlocksInsideTheMask) {
  const EmptySat sat(emptyMask(5, 4));
  EXPECT_EQ(sat.empties({-3, -3, 10, 10}), 20);
  EXPECT_FALSE(sat.isEmpty({-1, 0, 2, 2}));
  EXPECT_EQ(sat.empties({3, 3, 1, 1}), 0); // inverted: no blocks
  EXPECT_EQ((BlockRect{3, 3, 1, 1}.area()), 0);
}

TEST(RoiSat, TreatsAMaskOfTheWrongSizeAsNoBlocks) {
  BlockMask mask = emptyMask(4, 4);
  mask.occupied.pop_back();
  const EmptySat sat(mask);
  EXPECT_EQ(sat.cols(), 0);
  EXPECT_EQ(sat.empties({0, 0, 4, 4}), 0);
  EXPECT_TRUE(largestHole(sat, {0, 0, 4, 4}, 1).empty());
  EXPECT_EQ(splitRegions(mask, {}, 16), (std::vector<BlockRect>{{0, 0, 4, 4}})); // unknown: read it all
  EXPECT_TRUE(splitRegions(BlockMask{-2, 3, {}}, {}, 16).empty());
}

TEST(RoiHole, IsEmptyAndInsideWithin) {
  std::mt19937 rng(12);
  for (int i = 0; i < 400; ++i) {
    const Size size = sizes[std::size_t(i) % sizes.size()];
    const BlockMask mask = i % 3 == 0   ? blobMask(rng, size.cols, size.rows)
                           : i % 3 == 1 ? terrainMask(rng, size.cols, size.rows)
                                        : randomMask(rng, size.cols, size.rows, 0.1 + 0.8 * (i % 7) / 7.0);
    const EmptySat sat(mask);
    const BlockRect within = i % 4 == 0 ? BlockRect{0, 0, size.cols, size.rows} : randomRect(rng, size.cols, size.rows);
    const BlockRect hole = largestHole(sat, within, 1);
    const bool anyEmpty = bruteEmpties(mask, within) > 0;
    ASSERT_EQ(hole.empty(), !anyEmpty) << describe(within);
    if (!hole.empty()) {
      EXPECT_TRUE(hole.x0 >= within.x0 && hole.y0 >= within.y0 && hole.x1 <= within.x1 && hole.y1 <= within.y1)
          << describe(hole) << " in " << describe(within);
      EXPECT_EQ(bruteEmpties(mask, hole), hole.area()) << describe(hole);
      EXPECT_LE(hole.area(), bruteLargestHole(mask, within));
    }
  }
}

TEST(RoiHole, FindsTheOnlyRectangularHole) {
  std::mt19937 rng(13);
  for (int i = 0; i < 500; ++i) {
    const Size size = sizes[std::size_t(i) % sizes.size()];
    const BlockRect hole = randomRect(rng, size.cols, size.rows);
    if (hole.empty()) {
      continue;
    }
    const BlockMask mask = frameMask(size.cols, size.rows, {0, 0, size.cols, size.rows}, hole);
    const EmptySat sat(mask);
    ASSERT_EQ(largestHole(sat, {0, 0, size.cols, size.rows}, 1), hole) << size.cols << "x" << size.rows;
    // A `within` that cuts the hole: the hole's part inside it.
    const BlockRect within = randomRect(rng, size.cols, size.rows);
    const BlockRect part{std::max(hole.x0, within.x0), std::max(hole.y0, within.y0), std::min(hole.x1, within.x1),
                         std::min(hole.y1, within.y1)};
    const BlockRect found = largestHole(sat, within, 1);
    if (part.empty()) {
      EXPECT_TRUE(found.empty()) << describe(found);
    } else {
      EXPECT_EQ(found, part) << describe(found) << " in " << describe(within);
    }
  }
}

TEST(RoiHole, ReportsNoHoleBelowTheMinimum) {
  std::mt19937 rng(14);
  for (int i = 0; i < 200; ++i) {
    const BlockMask mask = i % 2 == 0 ? blobMask(rng, 80, 64) : randomMask(rng, 33, 17, 0.2);
    const EmptySat sat(mask);
    const BlockRect within{0, 0, mask.cols, mask.rows};
    const int found = largestHole(sat, within, 1).area();
    for (const int minBlocks : {0, 1, 2, found, found + 1, 100, bruteLargestHole(mask, within) + 1}) {
      const BlockRect hole = largestHole(sat, within, minBlocks);
      // The minimum only stops the search early: the same hole or none.
      EXPECT_EQ(hole.area(), found >= minBlocks ? found : 0) << minBlocks;
    }
  }
}

// The growth is exact for the holes with the starting block as top-left
// corner (the square bounds one side of any such hole; the phase along the
// other side reaches, for each length of the bounded side, the longest hole),
// so the scan over all blocks finds a largest empty rectangle.
TEST(RoiHole, FindsTheLargestEmptyRectangle) {
  std::mt19937 rng(15);
  for (const std::string kind : {"random5", "random30", "random70", "blobs", "terrain", "ring"}) {
    for (int i = 0; i < 60; ++i) {
      const Size size = i % 2 == 0 ? Size{80, 64} : sizes[std::size_t(i / 2) % sizes.size()];
      const BlockMask mask = makeMask(kind, rng, size);
      const BlockRect within =
          i % 3 == 0 ? randomRect(rng, size.cols, size.rows) : BlockRect{0, 0, size.cols, size.rows};
      ASSERT_EQ(largestHole(EmptySat(mask), within, 1).area(), bruteLargestHole(mask, within))
          << kind << " " << i << " in " << describe(within);
    }
  }
}

TEST(RoiSplit, GivesNoRegionsWithoutOccupiedBlocks) {
  for (const Size size : sizes) {
    EXPECT_TRUE(splitRegions(emptyMask(size.cols, size.rows), {}, size.cols * size.rows).empty());
  }
  EXPECT_TRUE(splitRegions(emptyMask(0, 0), {}, 0).empty());
}

TEST(RoiSplit, GivesTheWholeOfAFullMask) {
  for (const Size size : sizes) {
    const auto regions = splitRegions(fullMask(size.cols, size.rows), {}, size.cols * size.rows);
    EXPECT_EQ(regions, (std::vector<BlockRect>{{0, 0, size.cols, size.rows}}));
  }
}

TEST(RoiSplit, ShrinksToTheOccupiedBlocks) {
  BlockMask mask = emptyMask(80, 64);
  set(mask, 17, 9);
  EXPECT_EQ(splitRegions(mask, {}, 80 * 64), (std::vector<BlockRect>{{17, 9, 18, 10}}));
  set(mask, 27, 19);
  // Two blocks with no hole of 200 blocks between them: their bounding box.
  EXPECT_EQ(splitRegions(mask, {}, 80 * 64), (std::vector<BlockRect>{{17, 9, 28, 20}}));
  RoiOptions small;
  small.minHoleBlocks = 1;
  small.minHoleShare = 0;
  EXPECT_EQ(splitRegions(mask, small, 80 * 64), (std::vector<BlockRect>{{17, 9, 18, 10}, {27, 19, 28, 20}}));
}

TEST_P(RoiSplitOn, CoversEveryOccupiedBlockOnceWithTightRegions) {
  std::mt19937 rng(16);
  RoiOptions thesis; // the defaults
  RoiOptions small;
  small.minHoleBlocks = 2;
  small.minHoleShare = 0;
  for (const Size size : sizes) {
    for (int seed = 0; seed < 4; ++seed) {
      const BlockMask mask = makeMask(GetParam(), rng, size);
      for (const int maxRegions : {0, 1, 2, 3, 5, 16, 64}) {
        for (RoiOptions options : {thesis, small}) {
          options.maxRegions = maxRegions;
          const auto regions = splitRegions(mask, options, size.cols * size.rows);
          expectValidRegions(mask, regions, maxRegions,
                             GetParam() + " " + std::to_string(size.cols) + "x" + std::to_string(size.rows) + " seed " +
                                 std::to_string(seed) + " max " + std::to_string(maxRegions));
          if (maxRegions <= 1) {
            ASSERT_EQ(regions.size(), bruteOccupied(mask, {0, 0, size.cols, size.rows}) > 0 ? 1U : 0U);
          }
        }
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Roi, RoiSplitOn,
                         testing::Values("random5", "random30", "random70", "random97", "blobs", "terrain", "ring",
                                         "full", "empty"),
                         [](const testing::TestParamInfo<std::string>& param) { return param.param; });

TEST(RoiSplit, CutsNoHoleBelowTheThresholds) {
  std::mt19937 rng(17);
  for (int i = 0; i < 60; ++i) {
    const BlockMask mask = i % 3 == 0   ? blobMask(rng, 80, 64)
                           : i % 3 == 1 ? terrainMask(rng, 80, 64)
                                        : randomMask(rng, 80, 64, 0.3);
    const BlockRect box = boundingBox(mask);
    const int largest = bruteLargestHole(mask, box);
    RoiOptions absolute;
    absolute.minHoleBlocks = largest + 1;
    absolute.minHoleShare = 0;
    RoiOptions relative;
    relative.minHoleBlocks = 1;
    relative.minHoleShare = (largest + 0.5) / (80.0 * 64.0);
    for (const RoiOptions& options : {absolute, relative}) {
      const auto regions = splitRegions(mask, options, 80 * 64);
      ASSERT_EQ(regions.size(), box.empty() ? 0U : 1U);
      if (!box.empty()) {
        EXPECT_EQ(regions[0], box);
      }
    }
  }
  // One hole of 12x10 blocks in a full mask: cut out at 120 blocks, not at 121.
  const BlockMask holed = frameMask(80, 64, {0, 0, 80, 64}, {30, 20, 42, 30});
  RoiOptions options;
  options.minHoleShare = 0;
  options.minHoleBlocks = 121;
  EXPECT_EQ(splitRegions(holed, options, 80 * 64).size(), 1U);
  options.minHoleBlocks = 120;
  EXPECT_EQ(totalArea(splitRegions(holed, options, 80 * 64)), 80 * 64 - 120);
  // The share counts against the viewport, not the mask: 120 blocks of a
  // 12000-block viewport is 1 %.
  options.minHoleBlocks = 1;
  options.minHoleShare = 0.0101;
  EXPECT_EQ(splitRegions(holed, options, 12000).size(), 1U);
  options.minHoleShare = 0.0099;
  EXPECT_EQ(totalArea(splitRegions(holed, options, 12000)), 80 * 64 - 120);
}

TEST(RoiSplit, CutsARingCloseToItsBlocks) {
  // A rectangular frame: a center hole, cut out exactly by a pinwheel.
  const BlockMask frame = frameMask(80, 64, {10, 8, 70, 58}, {16, 14, 64, 52});
  const auto frameRegions = splitRegions(frame, {}, 80 * 64);
  expectValidRegions(frame, frameRegions, 16, "frame");
  EXPECT_EQ(totalArea(frameRegions), 60 * 50 - 48 * 38);
  EXPECT_EQ(frameRegions.size(), 4U);
  // A round ring: its hole is a disc, cut out in steps. With the default
  // thresholds only the inner square goes (the bounding box's corners hold
  // no 200-block rectangle); with small ones the corners follow.
  const BlockMask ring = ringMask(80, 64, 30, 20);
  const int blocks = bruteOccupied(ring, {0, 0, 80, 64});
  const int box = boundingBox(ring).area();
  const auto coarse = splitRegions(ring, {}, 80 * 64);
  expectValidRegions(ring, coarse, 16, "ring");
  RoiOptions fine;
  fine.minHoleBlocks = 8;
  fine.minHoleShare = 0;
  const auto regions = splitRegions(ring, fine, 80 * 64);
  expectValidRegions(ring, regions, 16, "ring, small holes");
  std::cout << "[ RING     ] " << blocks << " blocks, bounding box " << box << ", ROI area " << totalArea(coarse)
            << " in " << coarse.size() << " regions, with 8-block holes " << totalArea(regions) << " in "
            << regions.size() << "\n";
  EXPECT_LT(totalArea(coarse), box - 28 * 28); // at least the largest square in the disc
  EXPECT_LT(totalArea(regions), blocks + (box - blocks) / 3);
}

TEST(RoiSplit, DropsMostOfTheSkyOverATerrain) {
  std::mt19937 rng(18);
  for (int i = 0; i < 20; ++i) {
    const BlockMask mask = terrainMask(rng, 80, 64);
    const auto regions = splitRegions(mask, {}, 80 * 64);
    expectValidRegions(mask, regions, 16, "terrain");
    const int blocks = bruteOccupied(mask, {0, 0, 80, 64});
    const int box = boundingBox(mask).area();
    // Of the empty blocks in the bounding box, at most what thresholds and
    // the budget leave: never more than the box, usually far less.
    EXPECT_LE(totalArea(regions), box);
    EXPECT_GE(totalArea(regions), blocks);
  }
}

TEST(RoiSplit, SpendsTheRegionBudgetOnTheBiggestHoles) {
  // Two holes of different size, each in a full mask's quarter.
  BlockMask mask = fullMask(80, 64);
  for (int row = 4; row < 28; ++row) {
    for (int col = 4; col < 36; ++col) {
      set(mask, col, row, false); // 32x24
    }
  }
  for (int row = 40; row < 56; ++row) {
    for (int col = 50; col < 70; ++col) {
      set(mask, col, row, false); // 20x16
    }
  }
  RoiOptions options;
  options.minHoleShare = 0;
  options.maxRegions = 4;
  const auto regions = splitRegions(mask, options, 80 * 64);
  expectValidRegions(mask, regions, 4, "two holes");
  EXPECT_EQ(totalArea(regions), 80 * 64 - 32 * 24); // the big one is cut out
  options.maxRegions = 16;
  EXPECT_EQ(totalArea(splitRegions(mask, options, 80 * 64)), 80 * 64 - 32 * 24 - 20 * 16);
}

TEST(RoiPixels, ScalesBlocksAndClipsThePartialOnesToTheWindow) {
  const ScreenRect window{100, 50, 100 + 1281, 50 + 1025}; // 81x65 blocks, the last ones partial
  const auto pixels = parallel::toPixels({{0, 0, 2, 1}, {79, 63, 81, 65}, {3, 4, 5, 6}}, window);
  ASSERT_EQ(pixels.size(), 3U);
  EXPECT_EQ(pixels[0].x0, 100);
  EXPECT_EQ(pixels[0].y0, 50);
  EXPECT_EQ(pixels[0].x1, 132);
  EXPECT_EQ(pixels[0].y1, 66);
  EXPECT_EQ(pixels[1].x0, 100 + 79 * 16);
  EXPECT_EQ(pixels[1].y0, 50 + 63 * 16);
  EXPECT_EQ(pixels[1].x1, window.x1);
  EXPECT_EQ(pixels[1].y1, window.y1);
  EXPECT_EQ(pixels[2].x0, 148);
  EXPECT_EQ(pixels[2].y1, 146);
  EXPECT_TRUE(parallel::toPixels({{90, 0, 91, 1}}, window).empty()); // wholly outside
}

TEST(RoiBackoff, SkipsOneThreeSevenUpToSixtyFourFramesAfterFailures) {
  RoiBackoff backoff;
  std::vector<int> detected;
  for (int frame = 0; frame < 400; ++frame) {
    if (backoff.detect()) {
      detected.push_back(frame);
      backoff.report(true);
    }
  }
  // Skips of 1, 3, 7, 15, 31, 63, then 64 frames for good.
  EXPECT_EQ(detected, (std::vector<int>{0, 2, 6, 14, 30, 62, 126, 191, 256, 321, 386}));
}

TEST(RoiBackoff, DetectsEveryFrameWhileDetectionSucceedsAndResetsAfterASuccess) {
  RoiBackoff backoff;
  std::vector<int> detected;
  for (int frame = 0; frame < 40; ++frame) {
    if (backoff.detect()) {
      detected.push_back(frame);
      // Fails at 0, 2, 6, succeeds at 14 and 15, fails at 16, then succeeds.
      backoff.report(frame < 14 || frame == 16);
    }
  }
  std::vector<int> expected{0, 2, 6, 14, 15, 16};
  for (int frame = 18; frame < 40; ++frame) {
    expected.push_back(frame);
  }
  EXPECT_EQ(detected, expected);
  EXPECT_EQ(backoff.skipping(), 0);
}

TEST(RoiTracker, KeepsTheStateOfTheSameWindow) {
  RoiTracker tracker;
  const ScreenRect window{0, 0, 300, 300};
  RoiBackoff& first = tracker.backoffFor(window);
  first.report(true);
  RoiBackoff& again = tracker.backoffFor(window);
  EXPECT_EQ(&again, &first);
  EXPECT_EQ(again.skipping(), 1);
  EXPECT_EQ(tracker.size(), 1U);
}

TEST(RoiTracker, InheritsFromAWindowItOverlapsByMoreThanTwoThirds) {
  RoiTracker tracker;
  RoiBackoff& old = tracker.backoffFor({0, 0, 300, 300});
  old.report(true);
  old.report(true); // skipping 3
  // 250 of 300 columns: 5/6 of the old area.
  RoiBackoff& moved = tracker.backoffFor({50, 0, 350, 300});
  EXPECT_EQ(&moved, &old);
  EXPECT_EQ(moved.skipping(), 3);
  // The match took the new window: this one overlaps it by 190/300 < 2/3,
  // though it overlaps the first window by 240/300.
  RoiBackoff& fresh = tracker.backoffFor({-60, 0, 240, 300});
  EXPECT_NE(&fresh, &old);
  EXPECT_EQ(fresh.skipping(), 0);
  EXPECT_EQ(tracker.size(), 2U);
  // 2/3 of the old one's area counts against the old one: a window holding
  // all of a small old one inherits.
  RoiTracker other;
  other.backoffFor({10, 10, 20, 20}).report(true);
  EXPECT_EQ(other.backoffFor({0, 0, 1000, 1000}).skipping(), 1);
}

TEST(RoiTracker, StartsFreshAtTwoThirdsOrLess) {
  RoiTracker tracker;
  tracker.backoffFor({0, 0, 300, 300}).report(true);
  // Exactly 2/3 (200 of 300 columns) is not more than 2/3.
  EXPECT_EQ(tracker.backoffFor({100, 0, 400, 300}).skipping(), 0);
  // A small window inside a big old one covers little of it.
  RoiTracker other;
  other.backoffFor({0, 0, 1000, 1000}).report(true);
  EXPECT_EQ(other.backoffFor({10, 10, 20, 20}).skipping(), 0);
  EXPECT_EQ(other.size(), 2U);
}

TEST(RoiTracker, KeepsAtMostSixtyFourAreasDroppingTheLeastRecentlyUsed) {
  RoiTracker tracker;
  tracker.backoffFor({0, 0, 10, 10}).report(true);
  for (int i = 1; i < 100; ++i) {
    tracker.backoffFor({0, 0, 10, 10}); // kept in use
    tracker.backoffFor({i * 100, 0, i * 100 + 10, 10});
  }
  EXPECT_EQ(tracker.size(), RoiTracker::maxEntries);
  EXPECT_EQ(tracker.backoffFor({0, 0, 10, 10}).skipping(), 1);
  EXPECT_EQ(tracker.backoffFor({100, 0, 110, 10}).skipping(), 0); // dropped long ago
}
