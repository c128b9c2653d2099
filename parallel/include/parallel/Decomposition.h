#pragma once
// Decomposition: who renders what.
//
// Sort-first: the viewport is cut into vertical strips, one per rank, in
// rank order from the left. Sort-last: the rendering set (its tiles in their
// spatially coherent order) is laid on [0, 1] by cumulative cost and cut into
// data ranges, one per rank; a balancer moves the range boundaries. Hybrid:
// the ranks form groups of consecutive ranks; the strips go to the groups,
// and each group's ranks split its strip's share of the set into ranges.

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

// Hybrid's groups: `groups` groups of ranks / groups consecutive ranks, group
// g the ranks [g * size, (g + 1) * size), its first rank its leader (rank 0
// leads group 0). groups = 1 is sort-last, groups = ranks sort-first.
struct HybridLayout {
  int ranks = 1;
  int groups = 1;
  int size() const { return ranks / groups; } // ranks per group
  int group(int rank) const { return rank / size(); }
  int indexInGroup(int rank) const { return rank % size(); }
  int leader(int group) const { return group * size(); }
  std::vector<int> members(int group) const; // in rank order
  std::vector<int> leaders() const;          // in group order
};
// `groups` groups of `ranks`: an error unless 1 <= groups <= ranks and groups divides ranks.
terrain::Result<HybridLayout> hybridLayout(int ranks, int groups);

} // namespace parallel
