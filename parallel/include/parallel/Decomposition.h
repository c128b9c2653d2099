#pragma once
// Decomposition: who renders what.
//
// Sort-first: the viewport is cut into vertical strips, one per rank, in
// rank order from the left. Sort-last: the rendering set (its tiles in their
// spatially coherent order) is laid on [0, 1] by cumulative cost and cut into
// data ranges, one per rank; a balancer moves the range boundaries.

#include <terrain/Camera.h>
#include <terrain/Result.h>

#include <cstdint>
#include <vector>

namespace parallel {

// n strips [x_i, x_{i+1}) x [0, height) with x_i = floor(i * width / n):
// widths differ by at most one pixel and cover [0, width) exactly (strips are
// empty when n > width). n <= 0 gives no strips.
std::vector<terrain::ScreenRect> verticalStrips(int width, int height, int n);

// Strips between the given split points (the balancer's): splits.size() + 1
// strips; the splits must be non-decreasing in [0, width].
terrain::Result<std::vector<terrain::ScreenRect>> verticalStrips(int width, int height, const std::vector<int>& splits);

// A share [begin, end) of the rendering set's cost; the last range of a
// partition also holds its end, 1.
struct DataRange {
  double begin = 0;
  double end = 1;
};

// n equal ranges [i/n, (i+1)/n) partitioning [0, 1] (n <= 0: none).
std::vector<DataRange> equalRanges(int n);

// The owner (range index) of each item: item i covers [C_i, C_i + c_i] / C on
// [0, 1], where C_i is the cost of the items before it and C the total, and
// belongs to the range that contains the midpoint of that interval, so every
// item is in exactly one range. With zero total cost the items are laid out
// by count instead. Errors: a negative cost, or ranges that do not partition
// [0, 1] in order (begin of the first 0, end of each the begin of the next,
// end of the last 1, begin <= end).
terrain::Result<std::vector<int>> assignToRanges(const std::vector<std::int64_t>& costs,
                                                 const std::vector<DataRange>& ranges);

} // namespace parallel
