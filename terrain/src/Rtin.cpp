#include <terrain/Rtin.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>

namespace terrain::rtin {

namespace {

std::size_t at(int x, int y, int size) { return std::size_t(y) * std::size_t(size) + std::size_t(x); }

// A triangle of the RTIN: a and b end the hypotenuse, c is the right angle.
// Splitting it at the hypotenuse's midpoint m gives (c, a, m) and (b, c, m).
struct Tri {
  int ax, ay, bx, by, cx, cy;
  int mx() const { return (ax + bx) / 2; }
  int my() const { return (ay + by) / 2; }
  // Legs of one cell's length: the finest triangles, half a cell each.
  bool splittable() const { return std::abs(ax - cx) + std::abs(ay - cy) > 1; }
  Tri left() const { return {cx, cy, ax, ay, mx(), my()}; }
  Tri right() const { return {bx, by, cx, cy, mx(), my()}; }
};

// The two halves of the tile, split along its NW-SE diagonal.
std::array<Tri, 2> roots(int n) { return {Tri{0, 0, n, n, n, 0}, Tri{n, n, 0, 0, 0, n}}; }

// Calls `f` for every triangle `depth` splits below the roots.
template <typename F> void atDepth(const Tri& t, int depth, F&& f) {
  if (depth == 0) {
    f(t);
    return;
  }
  atDepth(t.left(), depth - 1, f);
  atDepth(t.right(), depth - 1, f);
}

// The largest vertical distance between the plane of `t` and the full
// surface, over the grid samples and cell centres in `t` (doubled lattice:
// samples at even coordinates, cell centres at odd ones).
double exactError(const Tri& t, const float* h, int size) {
  const long ax = 2L * t.ax, ay = 2L * t.ay, bx = 2L * t.bx, by = 2L * t.by, cx = 2L * t.cx, cy = 2L * t.cy;
  const double za = h[t.ay * size + t.ax], zb = h[t.by * size + t.bx], zc = h[t.cy * size + t.cx];
  const long area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
  const double inv = 1.0 / double(area);
  auto edge = [](long x0, long y0, long x1, long y1, long x, long y) {
    return (x1 - x0) * (y - y0) - (y1 - y0) * (x - x0);
  };
  const long x0 = std::min({ax, bx, cx}), x1 = std::max({ax, bx, cx});
  const long y0 = std::min({ay, by, cy}), y1 = std::max({ay, by, cy});
  double worst = 0;
  for (long y = y0; y <= y1; ++y) {
    for (long x = x0 + ((x0 ^ y) & 1); x <= x1; x += 2) { // x and y of one parity
      const long wa = edge(bx, by, cx, cy, x, y), wb = edge(cx, cy, ax, ay, x, y), wc = edge(ax, ay, bx, by, x, y);
      if ((area > 0 && (wa < 0 || wb < 0 || wc < 0)) || (area < 0 && (wa > 0 || wb > 0 || wc > 0))) {
        continue;
      }
      const double plane = (double(wa) * za + double(wb) * zb + double(wc) * zc) * inv;
      double surface = 0;
      if ((x & 1) == 0) {
        surface = h[(y / 2) * size + x / 2];
      } else { // a cell centre: the mean of the cell's NW and SE samples
        const long i = x / 2, j = y / 2;
        surface = 0.5 * (double(h[j * size + i]) + double(h[(j + 1) * size + i + 1]));
      }
      worst = std::max(worst, std::abs(plane - surface));
    }
  }
  return worst;
}

int depthOf(int n) { // splits from a root to the finest triangles
  int k = 0;
  while ((1 << k) < n) {
    ++k;
  }
  return 2 * k;
}

} // namespace

bool fits(int size, int validX, int validY) {
  const int n = size - 1;
  return n >= 2 && (n & (n - 1)) == 0 && validX == size && validY == size;
}

std::vector<float> splitErrors(const float* heights, int size, double scale) {
  const int n = size - 1;
  std::vector<float> errors(std::size_t(size) * std::size_t(size), 0.0f);
  const double s = std::abs(scale);
  // Finest splittable level first: a split takes its children's errors,
  // which both triangles sharing each child vertex have set by then.
  for (int depth = depthOf(n) - 1; depth >= 0; --depth) {
    for (const Tri& root : roots(n)) {
      atDepth(root, depth, [&](const Tri& t) {
        double e = exactError(t, heights, size) * s;
        const Tri l = t.left(), r = t.right();
        if (l.splittable()) {
          e = std::max({e, double(errors[at(l.mx(), l.my(), size)]), double(errors[at(r.mx(), r.my(), size)])});
        }
        float& split = errors[at(t.mx(), t.my(), size)];
        split = std::max(split, float(e));
      });
    }
  }
  return errors;
}

Mesh extract(const std::vector<float>& errors, int size, double tolerance) {
  const int n = size - 1;
  Mesh mesh;
  auto index = [&](int x, int y) { return std::uint32_t(y * size + x); };
  auto emit = [&](int ax, int ay, int bx, int by, int cx, int cy) {
    // Wound as the full grid's cells: a positive cross product in (column, row).
    if ((bx - ax) * (cy - ay) - (by - ay) * (cx - ax) < 0) {
      std::swap(bx, cx);
      std::swap(by, cy);
    }
    mesh.triangles.insert(mesh.triangles.end(), {index(ax, ay), index(bx, by), index(cx, cy)});
  };
  // Finest halves split NE-SW, per cell: a cell that gets both is drawn NW-SE.
  std::vector<std::uint8_t> halves(std::size_t(n) * std::size_t(n), 0);
  std::vector<Tri> across;
  auto visit = [&](auto&& self, const Tri& t) -> void {
    if (t.splittable() && double(errors[at(t.mx(), t.my(), size)]) > tolerance) {
      self(self, t.left());
      self(self, t.right());
      return;
    }
    if (!t.splittable() && (t.bx - t.ax) * (t.by - t.ay) < 0) {
      ++halves[at(std::min(t.ax, t.bx), std::min(t.ay, t.by), n)];
      across.push_back(t);
      return;
    }
    emit(t.ax, t.ay, t.bx, t.by, t.cx, t.cy);
  };
  for (const Tri& root : roots(n)) {
    visit(visit, root);
  }
  for (const Tri& t : across) {
    const int i = std::min(t.ax, t.bx), j = std::min(t.ay, t.by);
    std::uint8_t& count = halves[at(i, j, n)];
    if (count == 2) {
      emit(i, j, i + 1, j, i + 1, j + 1);
      emit(i, j, i + 1, j + 1, i, j + 1);
      count = 0; // once per cell
    } else if (count == 1) {
      emit(t.ax, t.ay, t.bx, t.by, t.cx, t.cy);
    }
  }
  // Edges on the border: both ends on the same side of the tile.
  auto onBorder = [&](std::uint32_t u, std::uint32_t v) {
    const int ux = int(u) % size, uy = int(u) / size, vx = int(v) % size, vy = int(v) / size;
    return (ux == vx && (ux == 0 || ux == n)) || (uy == vy && (uy == 0 || uy == n));
  };
  for (std::size_t k = 0; k < mesh.triangles.size(); k += 3) {
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t u = mesh.triangles[k + std::size_t(e)], v = mesh.triangles[k + std::size_t((e + 1) % 3)];
      if (onBorder(u, v)) {
        mesh.border.insert(mesh.border.end(), {u, v});
      }
    }
  }
  return mesh;
}

double bandTolerance(int band) { return band <= 0 ? 0.0 : std::ldexp(1.0, band - 8); }

BandTriangles trianglesPerBand(const std::vector<float>& errors, int size) {
  const int n = size - 1;
  // Vertices (interior, border) first active in each band's complement:
  // a vertex with error e is in the mesh of every band whose tolerance is below e.
  std::array<std::int64_t, kBands + 1> interior{}, border{};
  for (int y = 0; y <= n; ++y) {
    for (int x = 0; x <= n; ++x) {
      const bool corner = (x == 0 || x == n) && (y == 0 || y == n);
      const bool onBorder = x == 0 || x == n || y == 0 || y == n;
      const float e = errors[at(x, y, size)];
      // Bands 0 .. last have tolerance < e: count it in `last`, summed downwards below.
      int last = kBands - 1;
      if (!corner) {
        if (!(e > 0.0f)) {
          continue;
        }
        // e exactly a band's tolerance merges it in that band.
        last = bandBelow(double(e));
      }
      (onBorder ? border : interior)[std::size_t(last)] += 1;
    }
  }
  BandTriangles triangles{};
  std::int64_t v = 0, b = 0;
  for (int band = kBands - 1; band >= 0; --band) {
    b += border[std::size_t(band)];
    v += interior[std::size_t(band)] + border[std::size_t(band)];
    triangles[std::size_t(band)] = static_cast<std::uint32_t>(2 * v + b - 2);
  }
  return triangles;
}

} // namespace terrain::rtin
