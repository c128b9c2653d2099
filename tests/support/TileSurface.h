#pragma once
// The surface a stored tile draws, evaluated at a leaf sample: for tests that
// check geometric errors against the full-resolution data.

#include <terrain/Rtin.h>
#include <terrain/TileStore.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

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

// Raw height of a tile's adaptive mesh (Rtin.h) at tile-grid coordinates
// (fx, fy): the triangle that holds the point, interpolated.
class MeshSurface {
public:
  MeshSurface(const terrain::Tile& tile, const terrain::rtin::Mesh& mesh)
      : tile_(tile), mesh_(mesh), n_(tile.size - 1), cells_(std::size_t(n_) * std::size_t(n_)) {
    for (std::size_t k = 0; k < mesh_.triangles.size(); k += 3) {
      int x0 = n_, x1 = 0, y0 = n_, y1 = 0;
      for (int v = 0; v < 3; ++v) {
        const int i = int(mesh_.triangles[k + std::size_t(v)]) % tile.size,
                  j = int(mesh_.triangles[k + std::size_t(v)]) / tile.size;
        x0 = std::min(x0, i), x1 = std::max(x1, i), y0 = std::min(y0, j), y1 = std::max(y1, j);
      }
      for (int j = y0; j < y1; ++j) {
        for (int i = x0; i < x1; ++i) {
          cells_[std::size_t(j) * std::size_t(n_) + std::size_t(i)].push_back(k);
        }
      }
    }
  }
  double at(double fx, double fy) const {
    const int ci = std::clamp(int(fx), 0, n_ - 1), cj = std::clamp(int(fy), 0, n_ - 1);
    double best = 0, bestInside = -1e300;
    for (const std::size_t k : cells_[std::size_t(cj) * std::size_t(n_) + std::size_t(ci)]) {
      double px[3], py[3], pz[3];
      for (int v = 0; v < 3; ++v) {
        const auto i = mesh_.triangles[k + std::size_t(v)];
        px[v] = double(i % std::uint32_t(tile_.size));
        py[v] = double(std::uint32_t(i / std::uint32_t(tile_.size)));
        pz[v] = tile_.raw[i];
      }
      const double area = (px[1] - px[0]) * (py[2] - py[0]) - (py[1] - py[0]) * (px[2] - px[0]);
      const double w0 = ((px[2] - px[1]) * (fy - py[1]) - (py[2] - py[1]) * (fx - px[1])) / area;
      const double w1 = ((px[0] - px[2]) * (fy - py[2]) - (py[0] - py[2]) * (fx - px[2])) / area;
      const double w2 = 1.0 - w0 - w1;
      const double inside = std::min({w0, w1, w2}); // >= 0 inside; the most inside wins on shared edges
      if (inside > bestInside) {
        bestInside = inside;
        best = w0 * pz[0] + w1 * pz[1] + w2 * pz[2];
      }
    }
    return best;
  }

private:
  const terrain::Tile& tile_;
  terrain::rtin::Mesh mesh_;
  int n_;
  std::vector<std::vector<std::size_t>> cells_;
};

} // namespace parterra::test
