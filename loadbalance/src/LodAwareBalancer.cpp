#include "MinMaxSplit.h"
#include "Strategies.h"

namespace loadbalance {

// Equal triangles per rank from this frame's rendering set alone: no
// history, so no lag, and blind to rank speed and residency. Sort-first
// strips count every tile they meet (DrawnTriangles): the split that makes
// the most triangles any strip draws least.
std::vector<int> LodAwareBalancer::split(const Frame& frame, int ranks) {
  const DrawnTriangles triangles(frame, options_.wholeShare);
  auto cost = [&](int, int a, int b) { return triangles.of(a, b); };
  return withMinimumShare(minMaxBounds(frame.length, ranks, minimumUnits(frame.length, ranks, options_.minShare), cost),
                          frame.length, options_.minShare);
}

} // namespace loadbalance
