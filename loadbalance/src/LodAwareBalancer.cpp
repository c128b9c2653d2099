#include "Strategies.h"

namespace loadbalance {

// Equal triangles per rank from this frame's rendering set alone: no
// history, so no lag, and blind to rank speed and residency.
std::vector<int> LodAwareBalancer::split(const Frame& frame, int ranks) {
  return withMinimumShare(equalCostBounds(cumulativeTriangles(frame), ranks), frame.length, options_.minShare);
}

} // namespace loadbalance
