#pragma once
// Void filling: every no-data sample gets the inverse-distance-weighted mean
// (weights 1/d^2) of the first valid sample met along each of the 8 compass
// rays, searched up to `radius` samples. A filled value is a convex
// combination of valid samples that border the same void, so it lies within
// their range: a void never becomes a spike. Voids wider than twice the radius
// are closed by further passes that also use the samples filled before.
//
// The first pass at a sample depends only on samples within `radius` of it.
// The tiler relies on that to fill blocks independently and still agree on
// shared borders: with several blocks it allows one pass only and refuses
// voids that one pass cannot close (see `unfilled`).

#include <cstdint>
#include <vector>

namespace datatools {

struct VoidFillResult {
  std::uint64_t filled = 0;            // samples filled
  bool complete = true;                // every void was filled
  std::vector<std::uint32_t> unfilled; // indices of voids left (when not complete)
};

// `raw` and `voids` are w*h, row-major, w*h < 2^32. voids[i] != 0 marks a
// void; on return filled samples are marked 2, unfilled ones stay 1. With
// roundToInteger, fills are rounded. maxPasses 0: until done or stuck.
// Extra memory: 8 bytes per void sample.
VoidFillResult fillVoids(float* raw, std::uint8_t* voids, int w, int h, int radius, bool roundToInteger,
                         int maxPasses = 0);

} // namespace datatools
