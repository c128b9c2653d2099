#pragma once
// Void filling: every no-data sample gets the inverse-distance-weighted mean
// (weights 1/d^2) of the first valid sample met along each of the 8 compass
// rays, searched up to `radius` samples. A filled value is a convex
// combination of valid samples that border the same void, so it lies within
// their range: a void never becomes a spike. Voids wider than twice the radius
// are closed by further passes that also use the samples filled before and
// search each ray to its end: a known sample's row, column and diagonals are
// known after the next pass, and every ray meets them in the pass after, so
// at most four passes close any void.
//
// Each pass sweeps every ray direction once over the raster (a recurrence on
// the steps to the first known sample), so a pass costs O(w*h) whatever the
// radius and the voids' sizes.
//
// The first pass at a sample depends only on samples within `radius` of it.
// The tiler relies on that to fill blocks independently and still agree on
// shared borders: with several blocks it allows one pass only and refuses
// voids that one pass cannot close (see `unfilled`).

#include <cstdint>
#include <functional>
#include <vector>

namespace datatools {

// What fillVoids did.
struct VoidFillResult {
  std::uint64_t filled = 0;            // samples filled
  bool complete = true;                // every void was filled
  std::vector<std::uint32_t> unfilled; // indices of voids left (when not complete)
};

// Called before each pass with its number (from 1) and the voids left.
using VoidFillProgress = std::function<void(int pass, std::uint64_t voidsLeft)>;

// `raw` and `voids` are w*h, row-major, w*h < 2^32. voids[i] != 0 marks a
// void; on return filled samples are marked 2, unfilled ones stay 1. With
// roundToInteger, fills are rounded. maxPasses 0: until done or stuck.
// Extra memory: kVoidFillBytesPerVoid per void sample, and 8 bytes per column.
VoidFillResult fillVoids(float* raw, std::uint8_t* voids, int w, int h, int radius, bool roundToInteger,
                         int maxPasses = 0, const VoidFillProgress& progress = {});

// The index and the two sums a pending void holds during a pass.
constexpr int kVoidFillBytesPerVoid = 20;

} // namespace datatools
