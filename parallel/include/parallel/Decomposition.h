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

} // namespace parallel
