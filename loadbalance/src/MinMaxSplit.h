#pragma once
// What lod-aware and cache-aware share: sums over the tiles that meet a
// part, the triangles a part draws, and the exact min-max split.

#include <loadbalance/Balancer.h>

#include <functional>
#include <vector>

namespace loadbalance {

// A sum over the tiles that meet units [a, b), b > a, in O(1): those
// covering unit a, plus those beginning in (a, b).
class Overlap {
public:
  Overlap() = default;
  Overlap(const Frame& frame, const std::function<double(const Tile&)>& value) { assign(frame, value); }
  // The sums of `value` over `frame`'s tiles, in this Overlap's storage
  // (a balancer keeps its Overlaps from frame to frame, so a split does
  // not allocate and fault in new pages for each).
  void assign(const Frame& frame, const std::function<double(const Tile&)>& value);
  double of(int a, int b) const;
  // of(a, b) = head(a) + tail(b) for b > a: a part's sum as a term of its
  // start and one of its end.
  double head(int a) const { return covering_[std::size_t(a)] - beginsHere_[std::size_t(a) + 1]; }
  double tail(int b) const { return beginsHere_[std::size_t(b)]; }

private:
  std::vector<double> covering_;   // per unit: the sum over the tiles covering it
  std::vector<double> beginsHere_; // running sum over units of the tiles beginning there
};

// What drawing a part costs, in triangles. A rank draws every tile its
// part meets: in sort-first a tile across a strip bound is drawn by both
// strips, each paying its vertices and set-up whole (`wholeShare` of a
// triangle's cost) and the fill of its own columns only (the rest, spread
// over the tile's columns). Fill: `fillWeight` triangles per pixel of the
// tile's footprint, spread over its columns. In sort-last a range pays
// its share of each tile's units (a rank draws only its part of a tile's
// triangles, and fills about that share of it): the whole share is 0.
// The share of a tile's triangles a part that meets it pays whole under
// that rule: sort-first `wholeShare` within [0, 1] (1 if not finite),
// sort-last 0.
double wholeShareOf(const Frame& frame, double wholeShare);

class DrawCost {
public:
  DrawCost(const Frame& frame, double wholeShare, double fillWeight);
  double of(int a, int b) const;

private:
  double wholeShare_;
  std::vector<double> spread_; // cumulative, per unit
  Overlap whole_;
};

// The contiguous parts, in rank order, each at least `least` units wide,
// that make the largest cost(k, a, b) least; cost must not fall as b grows
// or rise as a grows. Whether a time T can be met is decided exactly (from
// the last rank back: the units each could start from and still finish),
// so the least T is found by bisection; the parts are then evened out
// under it (the other parts as even as the largest allows).
std::vector<int> minMaxBounds(int length, int ranks, int least, const std::function<double(int, int, int)>& cost);

// Among the contiguous parts, in rank order, each at least `least` units
// wide and each costing at most `limit` (cost as for minMaxBounds), those
// whose sum of fetch[k].of(a, b) over the ranks is least (exact: a dynamic
// programme over the bounds, each rank's starts a sliding window); ties go
// to the parts whose largest cost is least, a bound at a time. Empty when
// no split meets `limit`. fetch holds one Overlap per rank.
std::vector<int> leastFetchBounds(int length, int ranks, int least, double limit,
                                  const std::function<double(int, int, int)>& cost, const std::vector<Overlap>& fetch);

} // namespace loadbalance
