#include <terrain/MeshBuilder.h>

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace terrain {

MeshBuilder::MeshBuilder(const Manifest& manifest, const TileTable& table)
    : frame_(manifest), grid_(manifest.grid()), heightScale_(manifest.heightScale),
      heightOffset_(manifest.heightOffset), table_(table) {}

TileKey MeshBuilder::neighbourKey(const TileKey& k, int side) {
  static constexpr int kDx[4] = {-1, 1, 0, 0}, kDy[4] = {0, 0, -1, 1};
  return {k.level, k.x + kDx[side], k.y + kDy[side]};
}

MeshBuilder::Mesh MeshBuilder::build(const Tile& tile, const Neighbours& neighbours) const {
  const TileGrid& g = grid_;
  const int vx = tile.validX, vy = tile.validY;
  const double step = double(g.step(tile.key.level));
  const double x0 = double(g.leafX(tile.key)), y0 = double(g.leafY(tile.key));
  // Leaf position of vertex (i, j), clipped at the data edge.
  auto col = [&](int i) { return std::min(x0 + i * step, double(g.width - 1)); };
  auto row = [&](int j) { return std::min(y0 + j * step, double(g.height - 1)); };
  Mesh m;
  const auto c = frame_.toMetric(0.5 * (col(0) + col(vx - 1)), 0.5 * (row(0) + row(vy - 1)), 0.0);
  m.origin = glm::dvec3(c[0], c[1], c[2]);
  std::vector<glm::dvec3> p(std::size_t(vx) * vy);
  for (int j = 0; j < vy; ++j) {
    for (int i = 0; i < vx; ++i) {
      const auto q = frame_.toMetric(col(i), row(j), toMetres(tile.rawAt(i, j)));
      p[std::size_t(j) * vx + i] = glm::dvec3(q[0], q[1], q[2]);
    }
  }
  const TileInfo& info = table_.at(tile.key);
  // Skirts hide cracks towards coarser neighbours: as deep as a coarse
  // neighbour's edge can deviate, and a little more.
  const TileKey parent{tile.key.level - 1, tile.key.x / 2, tile.key.y / 2};
  const double parentError = tile.key.level > 0 ? table_.at(parent).error : info.error;
  const double skirt = 2.0 * std::max<double>(parentError, info.error) + 0.01 * step * frame_.sampleSpacing(x0, y0)[0];
  auto vertex = [&](const glm::dvec3& pos, const glm::dvec3& n, double h) {
    const glm::dvec3 rel = pos - m.origin;
    m.vertices.push_back({float(rel.x), float(rel.y), float(rel.z), packNormal(n), float(h)});
  };
  // The samples just beyond each edge, from the neighbour that shares it
  // (its second column or row from that edge), where it is at hand.
  const Tile* side[4] = {neighbours.west.get(), neighbours.east.get(), neighbours.north.get(), neighbours.south.get()};
  for (int k = 0; k < 4; ++k) {
    const Tile* n = side[k];
    // A west or east neighbour shares the rows, a north or south one the
    // columns; only a tile that ends at a full edge has a neighbour past it.
    const bool rows = k < 2;
    const bool fits = n != nullptr && n->validX >= 2 && n->validY >= 2 && (rows ? n->validY == vy : n->validX == vx) &&
                      (k != 1 || vx == g.tileSize + 1) && (k != 3 || vy == g.tileSize + 1);
    if (n == nullptr && table_.contains(neighbourKey(tile.key, k))) {
      m.missing |= 1u << k; // not at hand yet (one that is but does not fit never will)
    }
    if (!fits) {
      side[k] = nullptr;
    }
  }
  std::vector<glm::dvec3> beyond[4]; // west/east: one per row; north/south: one per column
  for (int k = 0; k < 4; ++k) {
    const Tile* n = side[k];
    if (n == nullptr) {
      continue;
    }
    const int count = k < 2 ? vy : vx;
    beyond[k].resize(std::size_t(count));
    for (int t = 0; t < count; ++t) {
      const int ni = k == 0 ? n->validX - 2 : k == 1 ? 1 : t;
      const int nj = k == 2 ? n->validY - 2 : k == 3 ? 1 : t;
      // Clipped at the data edge as the neighbour's own mesh clips it.
      const double lx = k == 0 ? x0 - step : k == 1 ? std::min(x0 + vx * step, double(g.width - 1)) : col(t);
      const double ly = k == 2 ? y0 - step : k == 3 ? std::min(y0 + vy * step, double(g.height - 1)) : row(t);
      const auto q = frame_.toMetric(lx, ly, toMetres(n->rawAt(ni, nj)));
      beyond[k][std::size_t(t)] = glm::dvec3(q[0], q[1], q[2]);
    }
  }
  auto at = [&](int i, int j) -> const glm::dvec3& {
    if (i < 0 && !beyond[0].empty()) {
      return beyond[0][std::size_t(j)];
    }
    if (i >= vx && !beyond[1].empty()) {
      return beyond[1][std::size_t(j)];
    }
    if (j < 0 && !beyond[2].empty()) {
      return beyond[2][std::size_t(i)];
    }
    if (j >= vy && !beyond[3].empty()) {
      return beyond[3][std::size_t(i)];
    }
    return p[std::size_t(std::clamp(j, 0, vy - 1)) * vx + std::size_t(std::clamp(i, 0, vx - 1))];
  };
  std::vector<glm::dvec3> normals(p.size());
  for (int j = 0; j < vy; ++j) {
    for (int i = 0; i < vx; ++i) {
      const glm::dvec3 dx = at(i + 1, j) - at(i - 1, j);
      const glm::dvec3 dy = at(i, j - 1) - at(i, j + 1);
      normals[std::size_t(j) * vx + i] = glm::normalize(glm::cross(dx, dy));
    }
  }
  m.vertices.reserve(p.size() + 2 * std::size_t(vx + vy));
  for (int j = 0; j < vy; ++j) {
    for (int i = 0; i < vx; ++i) {
      vertex(p[std::size_t(j) * vx + i], normals[std::size_t(j) * vx + i], toMetres(tile.rawAt(i, j)));
    }
  }
  // Skirts: the border ring once more, lowered (indices() joins them).
  for (const std::uint32_t r : borderRing(vx, vy)) {
    const int i = int(r) % vx, j = int(r) / vx;
    vertex(p[r] - glm::dvec3(0, 0, skirt), normals[r], toMetres(tile.rawAt(i, j)));
  }
  return m;
}

std::vector<std::uint32_t> MeshBuilder::indices(int vx, int vy) {
  std::vector<std::uint32_t> out;
  const std::vector<std::uint32_t> ring = borderRing(vx, vy);
  out.reserve(6 * std::size_t(vx - 1) * std::size_t(vy - 1) + 6 * ring.size());
  for (int j = 0; j + 1 < vy; ++j) {
    for (int i = 0; i + 1 < vx; ++i) {
      const auto a = std::uint32_t(j * vx + i), b = a + 1, c = a + std::uint32_t(vx), d = c + 1;
      out.insert(out.end(), {a, b, d, a, d, c}); // NW-SE diagonal, as the store's error assumes
    }
  }
  const auto base = std::uint32_t(vx) * std::uint32_t(vy);
  for (std::size_t k = 0; k < ring.size(); ++k) {
    const std::size_t n = (k + 1) % ring.size();
    appendSkirt(out, ring[k], ring[n], base + std::uint32_t(k), base + std::uint32_t(n));
  }
  return out;
}

glm::vec3 MeshBuilder::unpackNormal(std::uint32_t packed) {
  auto component = [&](int shift) {
    const std::uint32_t bits = (packed >> shift) & 0x3FFu;
    const int v = bits >= 512 ? int(bits) - 1024 : int(bits);
    return std::max(float(v) / 511.0f, -1.0f); // the GL rule for signed normalised integers
  };
  return {component(0), component(10), component(20)};
}

std::uint32_t MeshBuilder::packNormal(const glm::dvec3& n) {
  auto component = [](double v, int shift) {
    const auto q = static_cast<std::int32_t>(std::lround(std::clamp(v, -1.0, 1.0) * 511.0));
    return (static_cast<std::uint32_t>(q) & 0x3FFu) << shift;
  };
  return component(n.x, 0) | component(n.y, 10) | component(n.z, 20);
}

std::vector<std::uint32_t> MeshBuilder::borderRing(int vx, int vy) {
  std::vector<std::uint32_t> ring;
  ring.reserve(2 * std::size_t(vx + vy));
  for (int i = 0; i < vx; ++i) {
    ring.push_back(std::uint32_t(i));
  }
  for (int j = 1; j < vy; ++j) {
    ring.push_back(std::uint32_t(j * vx + vx - 1));
  }
  for (int i = vx - 2; i >= 0; --i) {
    ring.push_back(std::uint32_t((vy - 1) * vx + i));
  }
  for (int j = vy - 2; j >= 1; --j) {
    ring.push_back(std::uint32_t(j * vx));
  }
  return ring;
}

} // namespace terrain
