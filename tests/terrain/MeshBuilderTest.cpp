// MeshBuilder: tile meshes as the renderer uploads them, without GL, on a
// small synthetic store: the shared indices, tile-relative vertices, skirts,
// normals across borders and their packing.

#include <terrain/GeoFrame.h>
#include <terrain/LodSelector.h>
#include <terrain/MeshBuilder.h>
#include <terrain/StoreFormat.h>
#include <terrain/TileStore.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

using namespace terrain;

namespace {

// Raw heights at leaf sample (col, row).
using Heights = double (*)(double col, double row);
double flat(double, double) { return 40.0; }
// Curved both ways (so one-sided and central differences differ), in quarters: exact in float.
double curved(double col, double row) { return col * col + 0.5 * row * row + 0.25 * col * row; }

class MeshBuilderTest : public ::testing::Test {
protected:
  // 9 x 9 samples 10 m apart (unreferenced: x east, y north, the origin at
  // the centre sample) in 4-cell tiles: one root tile over 2 x 2 leaf
  // tiles. Raw heights are half metres above 100 m.
  static Manifest smallStore() {
    Manifest m;
    m.frame = FrameKind::Unreferenced;
    m.spacing = 10;
    m.width = 9;
    m.height = 9;
    m.tileSize = 4;
    m.levels = 2;
    m.heightScale = 0.5;
    m.heightOffset = 100;
    return m;
  }
  // Every tile exists: 3 m of error at the root, 1.5 m at the leaves.
  static TileTable tileTable(const Manifest& m) {
    const TileGrid g = m.grid();
    std::vector<std::vector<TileInfo>> levels(std::size_t(g.levels));
    for (int l = 0; l < g.levels; ++l) {
      TileInfo info;
      info.exists = true;
      info.error = l == 0 ? 3.0f : 1.5f;
      levels[std::size_t(l)].assign(std::size_t(g.tilesX(l)) * std::size_t(g.tilesY(l)), info);
    }
    return TileTable(g, std::move(levels));
  }
  Tile tile(const TileKey& key, Heights height) const {
    const TileGrid g = manifest_.grid();
    Tile t;
    t.key = key;
    t.size = g.tileSize + 1;
    t.validX = g.validX(key);
    t.validY = g.validY(key);
    t.raw.assign(std::size_t(t.size) * std::size_t(t.size), 0.0f);
    const double step = double(g.step(key.level));
    for (int j = 0; j < t.validY; ++j) {
      for (int i = 0; i < t.validX; ++i) {
        t.raw[std::size_t(j) * std::size_t(t.size) + std::size_t(i)] =
            float(height(double(g.leafX(key)) + i * step, double(g.leafY(key)) + j * step));
      }
    }
    return t;
  }
  std::shared_ptr<const Tile> shared(const TileKey& key, Heights height) const {
    return std::make_shared<const Tile>(tile(key, height));
  }
  // The metric position of leaf sample (col, row) of the curved surface.
  glm::dvec3 point(int col, int row) const {
    const auto p = frame_.toMetric(col, row, 0.5 * curved(col, row) + 100.0);
    return glm::dvec3(p[0], p[1], p[2]);
  }

  const Manifest manifest_ = smallStore();
  const TileTable table_ = tileTable(manifest_);
  const GeoFrame frame_{manifest_};
  const MeshBuilder builder_{manifest_, table_};
};

} // namespace

TEST_F(MeshBuilderTest, IndicesCoverEveryCellTwiceTrianglesAndTheSkirt) {
  for (const auto& [vx, vy] : {std::pair{5, 5}, std::pair{3, 4}, std::pair{65, 65}}) {
    SCOPED_TRACE(std::to_string(vx) + " x " + std::to_string(vy));
    const std::vector<std::uint32_t> indices = MeshBuilder::indices(vx, vy);
    const std::size_t cells = std::size_t(vx - 1) * std::size_t(vy - 1);
    const std::vector<std::uint32_t> ring = MeshBuilder::borderRing(vx, vy);
    ASSERT_EQ(ring.size(), 2 * std::size_t(vx + vy - 2)) << "every border vertex once";
    EXPECT_EQ(ring.front(), 0u) << "from the north-west corner";
    // Two triangles a cell, then the skirt quad under each border edge, two triangles.
    ASSERT_EQ(indices.size(), 3 * (2 * cells + 2 * ring.size()));
    const auto w = std::uint32_t(vx), base = std::uint32_t(vx) * std::uint32_t(vy);
    EXPECT_EQ(*std::max_element(indices.begin(), indices.end()), base + std::uint32_t(ring.size()) - 1)
        << "every lowered vertex is used, and nothing beyond them";
    // The cells, row by row: each split along its NW-SE diagonal, both halves wound alike.
    std::vector<int> upper(cells, 0), lower(cells, 0);
    for (std::size_t t = 0; t < 2 * cells; ++t) {
      std::array<std::uint32_t, 3> v{indices[3 * t], indices[3 * t + 1], indices[3 * t + 2]};
      const long turn = (long(v[1] % w) - long(v[0] % w)) * (long(v[2] / w) - long(v[0] / w)) -
                        (long(v[1] / w) - long(v[0] / w)) * (long(v[2] % w) - long(v[0] % w));
      EXPECT_GT(turn, 0) << "triangle " << t;
      std::sort(v.begin(), v.end());
      const std::uint32_t a = v[0];
      ASSERT_LT(a % w, w - 1) << "triangle " << t;
      ASSERT_EQ(v[2], a + w + 1) << "triangle " << t << " joins its cell's north-west and south-east corners";
      const std::size_t cell = std::size_t(a / w) * std::size_t(vx - 1) + std::size_t(a % w);
      ASSERT_LT(cell, cells);
      ASSERT_TRUE(v[1] == a + 1 || v[1] == a + w) << "triangle " << t;
      ++(v[1] == a + 1 ? upper : lower)[cell];
    }
    EXPECT_EQ(std::count(upper.begin(), upper.end(), 1), std::ptrdiff_t(cells));
    EXPECT_EQ(std::count(lower.begin(), lower.end(), 1), std::ptrdiff_t(cells));
    // The skirt: each triangle joins the border to its lowered copy, once,
    // facing out of the tile. In (column, row, up) coordinates a cell's
    // triangle (a, b, d) has the normal (b - a) x (d - a) = up: the face
    // the camera sees. A crack shows only from the side of the lower edge,
    // where the higher edge's skirt faces outward: inner faces are hidden
    // by the tile's own surface, and are not drawn.
    auto at = [&](std::uint32_t v) {
      const bool low = v >= base;
      const std::uint32_t top = low ? ring[v - base] : v, row = top / w, column = top % w;
      return std::array<double, 3>{double(column), double(row), low ? -1.0 : 0.0};
    };
    const double cx = 0.5 * (vx - 1), cy = 0.5 * (vy - 1);
    std::set<std::array<std::uint32_t, 3>> faces;
    for (std::size_t t = 2 * cells; t < indices.size() / 3; ++t) {
      const std::uint32_t a = indices[3 * t], b = indices[3 * t + 1], c = indices[3 * t + 2];
      std::array<std::uint32_t, 3> s{a, b, c};
      std::sort(s.begin(), s.end());
      EXPECT_TRUE(s[0] < base && s[2] >= base) << "skirt triangle " << t;
      EXPECT_TRUE(faces.insert(s).second) << "skirt triangle " << t << " drawn twice";
      const auto p = at(a), q = at(b), r = at(c);
      const double ux = q[0] - p[0], uy = q[1] - p[1], uz = q[2] - p[2];
      const double vx2 = r[0] - p[0], vy2 = r[1] - p[1], vz = r[2] - p[2];
      const double nx = uy * vz - uz * vy2, ny = uz * vx2 - ux * vz;
      const double mx = (p[0] + q[0] + r[0]) / 3 - cx, my = (p[1] + q[1] + r[1]) / 3 - cy;
      EXPECT_GT(nx * mx + ny * my, 0.0) << "skirt triangle " << t << " faces out of the tile";
    }
    EXPECT_EQ(faces.size(), 2 * ring.size());
  }
}

TEST_F(MeshBuilderTest, VerticesAreRelativeToTheTileCentre) {
  const Tile t = tile({1, 1, 0}, curved); // leaf columns 4..8, rows 0..4
  const MeshBuilder::Mesh mesh = builder_.build(t);
  const int vx = t.validX, vy = t.validY;
  ASSERT_EQ(mesh.vertices.size(), std::size_t(vx) * std::size_t(vy) + 2 * std::size_t(vx + vy - 2))
      << "grid and skirt ring";
  // The centre, leaf sample (6, 2) at height 0: 20 m east and 20 m north of the frame's origin.
  EXPECT_DOUBLE_EQ(mesh.origin.x, 20.0);
  EXPECT_DOUBLE_EQ(mesh.origin.y, 20.0);
  EXPECT_DOUBLE_EQ(mesh.origin.z, 0.0);
  for (int j = 0; j < vy; ++j) {
    for (int i = 0; i < vx; ++i) {
      const MeshBuilder::Vertex& v = mesh.vertices[std::size_t(j) * std::size_t(vx) + std::size_t(i)];
      const glm::dvec3 p = point(4 + i, j);
      EXPECT_NEAR(mesh.origin.x + v.x, p.x, 1e-4) << i << ", " << j;
      EXPECT_NEAR(mesh.origin.y + v.y, p.y, 1e-4) << i << ", " << j;
      EXPECT_NEAR(mesh.origin.z + v.z, p.z, 1e-4) << i << ", " << j;
      EXPECT_LE(std::max(std::abs(v.x), std::abs(v.y)), 20.0f) << "offsets are small";
      EXPECT_EQ(v.height, float(0.5 * t.rawAt(i, j) + 100.0)) << "metres, in the manifest's units";
    }
  }
}

TEST_F(MeshBuilderTest, SkirtsHangBelowTheBorderByTwiceTheCoarserError) {
  // 2 x 3 m (the root's error, above the leaves' 1.5 m), and a hundredth
  // of the tile's sample step (10 m at the leaves, 20 m at the root).
  for (const auto& [key, depth] : {std::pair{TileKey{1, 0, 1}, 6.1}, std::pair{TileKey{0, 0, 0}, 6.2}}) {
    SCOPED_TRACE(key.str());
    const Tile t = tile(key, curved);
    const MeshBuilder::Mesh mesh = builder_.build(t);
    const std::vector<std::uint32_t> ring = MeshBuilder::borderRing(t.validX, t.validY);
    const std::size_t base = std::size_t(t.validX) * std::size_t(t.validY);
    ASSERT_EQ(mesh.vertices.size(), base + ring.size());
    for (std::size_t k = 0; k < ring.size(); ++k) {
      const MeshBuilder::Vertex& top = mesh.vertices[ring[k]];
      const MeshBuilder::Vertex& low = mesh.vertices[base + k];
      EXPECT_EQ(low.x, top.x) << k;
      EXPECT_EQ(low.y, top.y) << k;
      EXPECT_NEAR(double(top.z) - double(low.z), depth, 1e-4) << k;
      EXPECT_EQ(low.normal, top.normal) << k;
      EXPECT_EQ(low.height, top.height) << k;
    }
  }
}

TEST_F(MeshBuilderTest, NormalsOfAFlatTileAreUp) {
  for (const TileKey& key : {TileKey{0, 0, 0}, TileKey{1, 1, 1}}) {
    const MeshBuilder::Mesh mesh = builder_.build(tile(key, flat));
    for (const MeshBuilder::Vertex& v : mesh.vertices) { // skirt included
      const glm::vec3 n = MeshBuilder::unpackNormal(v.normal);
      EXPECT_EQ(n, glm::vec3(0.0f, 0.0f, 1.0f)) << key.str() << ": " << n.x << ", " << n.y << ", " << n.z;
    }
  }
}

TEST_F(MeshBuilderTest, NormalsAcrossABorderUseTheNeighboursSamples) {
  // b is a's east neighbour; the store has none west or north of a, none east or north of b.
  const TileKey a{1, 0, 0}, b{1, 1, 0};
  const auto ta = shared(a, curved), tb = shared(b, curved);
  const MeshBuilder::Mesh ma = builder_.build(*ta, {nullptr, tb, nullptr, shared({1, 0, 1}, curved)});
  const MeshBuilder::Mesh mb = builder_.build(*tb, {ta, nullptr, nullptr, shared({1, 1, 1}, curved)});
  EXPECT_EQ(ma.missing, 0u) << "every neighbour the store has was at hand";
  EXPECT_EQ(mb.missing, 0u);
  const int vx = ta->validX, vy = ta->validY;
  ASSERT_EQ(vx, 5);
  ASSERT_EQ(tb->validY, vy);
  auto roundsTo = [](const glm::vec3& n, const glm::dvec3& ref) {
    const double tolerance = 0.5 / 511 + 1e-6; // 10-bit rounding
    return std::abs(n.x - ref.x) <= tolerance && std::abs(n.y - ref.y) <= tolerance &&
           std::abs(n.z - ref.z) <= tolerance;
  };
  // Alone, a falls back to one-sided differences on its edges, and says
  // which of its neighbours (east and south) it lacked.
  const MeshBuilder::Mesh alone = builder_.build(*ta);
  EXPECT_EQ(alone.missing, 2u | 8u);
  for (int j = 0; j < vy; ++j) {
    const std::size_t east = std::size_t(j) * std::size_t(vx) + std::size_t(vx - 1);
    const std::size_t west = std::size_t(j) * std::size_t(tb->validX);
    // The shared edge, leaf column 4: both tiles shade it alike.
    EXPECT_EQ(ma.vertices[east].normal, mb.vertices[west].normal) << "row " << j;
    EXPECT_EQ(ma.vertices[east].height, mb.vertices[west].height) << "row " << j;
    // Central differences across it (rows clamped at the store's north edge;
    // the south neighbour gives row 5).
    const int north = std::max(j - 1, 0);
    const glm::dvec3 central = glm::normalize(glm::cross(point(5, j) - point(3, j), point(4, north) - point(4, j + 1)));
    EXPECT_TRUE(roundsTo(MeshBuilder::unpackNormal(ma.vertices[east].normal), central)) << "row " << j;
    const glm::dvec3 oneSided =
        glm::normalize(glm::cross(point(4, j) - point(3, j), point(4, north) - point(4, std::min(j + 1, vy - 1))));
    EXPECT_TRUE(roundsTo(MeshBuilder::unpackNormal(alone.vertices[east].normal), oneSided)) << "row " << j;
    EXPECT_NE(alone.vertices[east].normal, ma.vertices[east].normal) << "row " << j;
  }
  // Interior normals do not depend on the neighbours.
  for (int j = 1; j + 1 < vy; ++j) {
    for (int i = 1; i + 1 < vx; ++i) {
      const std::size_t v = std::size_t(j) * std::size_t(vx) + std::size_t(i);
      EXPECT_EQ(alone.vertices[v].normal, ma.vertices[v].normal) << i << ", " << j;
    }
  }
}

TEST_F(MeshBuilderTest, PackedNormalsRoundTrip) {
  std::vector<glm::dvec3> normals{glm::dvec3(1.0, 0.0, 0.0),  glm::dvec3(-1.0, 0.0, 0.0), glm::dvec3(0.0, 1.0, 0.0),
                                  glm::dvec3(0.0, -1.0, 0.0), glm::dvec3(0.0, 0.0, 1.0),  glm::dvec3(0.0, 0.0, -1.0)};
  // The axes come back exactly, -1 included (10-bit two's complement).
  for (const glm::dvec3& n : normals) {
    EXPECT_EQ(MeshBuilder::unpackNormal(MeshBuilder::packNormal(n)), glm::vec3(n));
  }
  std::mt19937 random(7);
  std::normal_distribution<double> gauss;
  for (int k = 0; k < 1000; ++k) {
    const double x = gauss(random), y = gauss(random), z = gauss(random);
    normals.push_back(glm::normalize(glm::dvec3(x, y, z)));
  }
  for (const glm::dvec3& n : normals) {
    const glm::vec3 back = MeshBuilder::unpackNormal(MeshBuilder::packNormal(n));
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(back[c], n[c], 0.5 / 511 + 1e-6) << n.x << ", " << n.y << ", " << n.z;
    }
  }
}
