#include "MinMaxSplit.h"
#include "Strategies.h"

namespace loadbalance {

// Equal cost per rank from this frame's rendering set alone: each tile's
// triangles plus `fillWeight` a pixel of its screen rectangle. No history,
// so no lag, and blind to rank speed and residency. Sort-first strips
// count every tile they meet (DrawCost): the split that makes the most any
// strip costs least.
std::vector<int> LodAwareBalancer::split(const Frame& frame, int ranks) {
  const DrawCost triangles(frame, options_.wholeShare, options_.fillWeight);
  auto cost = [&](int, int a, int b) { return triangles.of(a, b); };
  return withMinimumShare(minMaxBounds(frame.length, ranks, minimumUnits(frame.length, ranks, options_.minShare), cost),
                          frame.length, options_.minShare);
}

} // namespace loadbalance
