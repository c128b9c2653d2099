#pragma once
// Adaptive tile meshes: a right-triangulated irregular network (RTIN, the
// scheme of mapbox/martini) over one tile's (2^k + 1)^2 grid, in two stages
// of different costs: splitErrors() once per tile (the cache's loader
// threads), extract() per tolerance (the renderer, cached per band).
//
// Exactness. A split's error is the largest vertical distance between the
// triangle it splits and the tile's full surface -- cells split NW-SE, the
// surface the store's errors are computed for -- over the whole triangle:
// the difference of two piecewise-linear surfaces has its extremes at the
// vertices of their overlay, which are the grid samples and cell centres
// inside the triangle, and all of those are measured. A split's error is at
// least its children's and its hypotenuse neighbour's (the two share the
// split vertex), so the mesh extracted for a tolerance is conforming (no
// T-junctions inside the tile) and no point of it lies farther than the
// tolerance from the full surface. A cell whose two halves are both at the
// finest level is drawn split NW-SE, as the full surface is: at tolerance 0
// the mesh is the full surface, merged only where it is exactly planar.
//
// Pure functions; any thread.

#include <array>
#include <bit>
#include <cstdint>
#include <vector>

namespace terrain::rtin {

// Whether a tile of `size` samples per side with `validX` x `validY` valid
// samples can be simplified: size = 2^k + 1 (k >= 1) and the tile is whole.
bool fits(int size, int validX, int validY);

// The split error at every grid vertex (size x size, row-major; 0 where no
// split has its vertex), in metres: `heights` raw samples, `scale` metres
// per raw unit (its magnitude is used).
std::vector<float> splitErrors(const float* heights, int size, double scale);

// What extract() gives.
struct Mesh {
  std::vector<std::uint32_t> triangles; // grid indices, 3 per triangle, wound as the full grid's cells
  std::vector<std::uint32_t> border;    // grid indices, 2 per edge: the mesh's edges on the tile's border
};

// The coarsest conforming mesh within `tolerance` metres of the full surface.
Mesh extract(const std::vector<float>& errors, int size, double tolerance);

// The tolerances meshes are drawn at: band 0 is tolerance 0 (the full
// surface), band b >= 1 is 2^(b - 8) m, up to 2^16 m.
inline constexpr int kBands = 25;
double bandTolerance(int band);
// The largest band whose tolerance is at most `tolerance` (0 for NaN or less than band 1's).
constexpr int bandFor(double tolerance) {
  if (!(tolerance >= 0x1p-7)) { // NaN, negative, below band 1's tolerance
    return 0;
  }
  // 2^(b - 8) <= tolerance exactly when b - 8 <= the tolerance's binary
  // exponent: read off its bits, no logarithm to round (infinity's is 1024).
  const int exponent = int((std::bit_cast<std::uint64_t>(tolerance) >> 52) & 0x7FFu) - 1023;
  return exponent + 8 < kBands - 1 ? exponent + 8 : kBands - 1;
}
// The largest band whose tolerance is below `error` > 0 (0 when only band
// 0's is): the bands whose meshes hold a split vertex of that error.
constexpr int bandBelow(double error) {
  if (!(error > 0)) {
    return 0;
  }
  // Below `error` is at most the double just under it: its bits less one
  // (a positive double; infinity's is the largest finite one).
  return bandFor(std::bit_cast<double>(std::bit_cast<std::uint64_t>(error) - 1));
}

// What each band's mesh of a tile draws: its triangles plus the skirt the
// renderer hangs on its border edges (2 triangles an edge: a quad, its
// outer face).
using BandTriangles = std::array<std::uint32_t, kBands>;
// From the split errors alone, in one pass over the vertices, without
// extracting: a mesh's vertices are the tile's corners and the split
// vertices whose error exceeds the tolerance, and a triangulation of a
// square with V vertices, B of them on its border, has 2V - B - 2 triangles
// and B border edges (Euler), so a band draws 2V + B - 2.
BandTriangles trianglesPerBand(const std::vector<float>& errors, int size);

} // namespace terrain::rtin
