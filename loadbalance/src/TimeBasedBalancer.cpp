#include "Strategies.h"

#include <algorithm>
#include <cmath>

namespace loadbalance {

// Equalizer's load equalizer: each rank's last time is taken as spread
// evenly over the part it had, the bounds that would have given every rank
// the same time are found on that piecewise-even load, and the bounds move
// towards them by (1 - damping). The time is what Equalizer measures, a
// channel's drawing (select .. read-back), not the application's own data
// loading (the fetch wait), as the thesis (ch. 4.7) describes. It sees
// times only: not why a rank was slow, and not what the next frame holds.
std::vector<int> TimeBasedBalancer::split(const Frame& frame, int ranks) {
  const int length = frame.length;
  if (frame.bounds.size() != std::size_t(ranks) + 1 || frame.ranks.size() != std::size_t(ranks)) {
    return withMinimumShare(equalBounds(length, ranks), length, options_.minShare);
  }
  std::vector<int> previous = withMinimumShare(frame.bounds, length, options_.minShare);
  std::vector<double> cumulative(std::size_t(length) + 1, 0.0);
  for (int k = 0; k < ranks; ++k) {
    const int b = previous[std::size_t(k)], e = previous[std::size_t(k) + 1];
    const RankReport& r = frame.ranks[std::size_t(k)];
    const double drawn = r.renderMs - (std::isfinite(r.fetchMs) ? std::max(r.fetchMs, 0.0) : 0.0);
    const double t = std::isfinite(drawn) ? std::max(0.0, drawn) : 0.0;
    for (int u = b; u < e; ++u) {
      cumulative[std::size_t(u) + 1] = cumulative[std::size_t(u)] + t / (e - b);
    }
  }
  const std::vector<int> target = equalCostBounds(cumulative, ranks);
  const double damping = std::clamp(options_.damping, 0.0, 1.0);
  std::vector<int> bounds(std::size_t(ranks) + 1);
  for (int k = 0; k <= ranks; ++k) {
    bounds[std::size_t(k)] =
        int(std::lround(damping * previous[std::size_t(k)] + (1 - damping) * target[std::size_t(k)]));
  }
  return withMinimumShare(std::move(bounds), length, options_.minShare);
}

} // namespace loadbalance
