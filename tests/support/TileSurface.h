#pragma once
// The surface a stored tile draws, evaluated at a leaf sample: for tests that
// check geometric errors against the full-resolution data.

#include <terrain/TileStore.h>

#include <algorithm>
#include <cstdint>

namespace parterra::test {

// Raw height of `tile`'s triangulated surface (cells split along the NW-SE
// diagonal) at leaf offset (dx, dy) from its north-west sample; `step` is the
// tile's leaf samples per cell.
inline double surfaceAt(const terrain::Tile& tile, int tileSize, std::int64_t step, std::int64_t dx, std::int64_t dy) {
  const double fx = double(dx) / double(step), fy = double(dy) / double(step);
  const int cx = std::min(static_cast<int>(fx), tileSize - 1), cy = std::min(static_cast<int>(fy), tileSize - 1);
  const double u = fx - cx, v = fy - cy;
  const double a = tile.rawAt(cx, cy), b = tile.rawAt(cx + 1, cy), c = tile.rawAt(cx, cy + 1),
               d = tile.rawAt(cx + 1, cy + 1);
  // Upper-right triangle (u >= v) is a, b, d; lower-left a, c, d.
  return u >= v ? a + u * (b - a) + v * (d - b) : a + v * (c - a) + u * (d - c);
}

} // namespace parterra::test
