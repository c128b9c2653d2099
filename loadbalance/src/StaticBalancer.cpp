#include "Strategies.h"

namespace loadbalance {

// Equal parts whatever the frame holds: equal strip widths, equal tile counts.
std::vector<int> StaticBalancer::split(const Frame& frame, int ranks) {
  return withMinimumShare(equalBounds(frame.length, ranks), frame.length, options_.minShare);
}

} // namespace loadbalance
