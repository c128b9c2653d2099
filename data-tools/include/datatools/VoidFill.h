#pragma once
// Void filling: every no-data sample gets the inverse-distance-weighted mean
// (weights 1/d^2) of the first valid sample met along each of the 8 compass
// rays, searched up to `radius` samples. A filled value is a convex
// combination of valid samples that border the same void, so it lies within
// their range: a void never becomes a spike. Voids wider than twice the radius
// are closed by further passes that also use the samples filled before.
// The result at a sample depends only on samples within `radius` of it (first
// pass), which is what lets the tiler fill windows independently and still
// agree on shared borders.

#include <cstdint>

namespace datatools {

struct VoidFillResult {
  std::uint64_t filled = 0; // samples filled
  bool complete = true;     // false when the window holds no valid sample at all
};

// `raw` and `voids` are w*h, row-major; filled samples keep voids[i] = 1 (the
// flag says "this value was filled"). With roundToInteger, fills are rounded.
VoidFillResult fillVoids(float* raw, const std::uint8_t* voids, int w, int h, int radius, bool roundToInteger);

} // namespace datatools
