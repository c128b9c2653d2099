#include "MinMaxSplit.h"
#include "Strategies.h"

#include <cmath>

namespace loadbalance {

// Equal cost per rank from this frame's rendering set: each tile's
// triangles plus the fill weight a pixel of its footprint, times what the
// tile (sort-last) or its columns (sort-first) measured when last drawn
// (measuredCosts: CostCorrection.h). The split has no history, so no lag:
// what carries over is the model's error (and a measured fill weight, a
// property of the machine, fitted over the run). Blind to residency, and,
// with the model alone, to rank speed. Sort-first strips count every tile
// they meet (DrawCost): the split that makes the most any strip costs
// least.
std::vector<int> LodAwareBalancer::split(const Frame& frame, int ranks) {
  const double fill = fill_.of(frame, ranks);
  if (options_.measuredCosts && frame.ranks.size() == std::size_t(ranks)) {
    correction_.learn(frame.ranks);
  }
  const Frame costed = options_.measuredCosts ? correction_.corrected(frame) : frame;
  const DrawCost triangles(costed, options_.wholeShare, fill);
  auto cost = [&](int, int a, int b) { return triangles.of(a, b); };
  std::vector<int> bounds =
      withMinimumShare(minMaxBounds(costed.length, ranks, minimumUnits(costed.length, ranks, options_.minShare), cost),
                       costed.length, options_.minShare);
  if (options_.measuredCosts) {
    correction_.remember(costed, bounds, partsOf(costed, bounds, options_.wholeShare, fill));
  }
  return bounds;
}

double FillWeight::of(const Frame& frame, int ranks) {
  if (fixed_ >= 0) {
    last_ = std::isfinite(fixed_) ? fixed_ : 0.0;
    return last_;
  }
  if (frame.ranks.size() == std::size_t(ranks)) {
    fit_.add(frame.ranks);
  }
  last_ = fit_.weight();
  return last_;
}

} // namespace loadbalance
