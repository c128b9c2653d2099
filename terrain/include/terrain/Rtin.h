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

struct Mesh {
  std::vector<std::uint32_t> triangles; // grid indices, 3 per triangle, wound as the full grid's cells
  std::vector<std::uint32_t> border;    // grid indices, 2 per edge: the mesh's edges on the tile's border
};

// The coarsest conforming mesh within `tolerance` metres of the full surface.
Mesh extract(const std::vector<float>& errors, int size, double tolerance);

} // namespace terrain::rtin
