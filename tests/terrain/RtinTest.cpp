// Adaptive tile meshes (Rtin.h): on random and real tiles, every extracted
// mesh is conforming, wound as the full grid, within its tolerance of the
// full surface at every sample and cell centre, and coarser as the
// tolerance grows; planes cost two triangles.

#include <terrain/Rtin.h>
#include <terrain/TileStore.h>

#include <datatools/Tiler.h>

#include "TestSupport.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <unistd.h>

using namespace terrain;

namespace {

// The full surface (cells split NW-SE) on the doubled lattice: samples at
// even coordinates, cell centres at odd ones.
std::size_t at(int x, int y, int size) { return std::size_t(y) * std::size_t(size) + std::size_t(x); }

double fullSurface(const std::vector<float>& h, int size, int x, int y) {
  if (x % 2 == 0) {
    return h[at(x / 2, y / 2, size)];
  }
  return 0.5 * (h[at(x / 2, y / 2, size)] + h[at(x / 2 + 1, y / 2 + 1, size)]);
}

// Checks one mesh against the full surface; returns the largest deviation.
double checkMesh(const std::vector<float>& h, int size, const rtin::Mesh& mesh, const std::string& what) {
  const int n = size - 1, lattice = 2 * n + 1;
  std::vector<double> drawn(std::size_t(lattice) * std::size_t(lattice), -1e300);
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  long doubledArea = 0;
  for (std::size_t k = 0; k < mesh.triangles.size(); k += 3) {
    int px[3], py[3];
    double pz[3];
    for (int v = 0; v < 3; ++v) {
      const std::uint32_t i = mesh.triangles[k + std::size_t(v)];
      px[v] = 2 * int(i % std::uint32_t(size));
      py[v] = 2 * int(i / std::uint32_t(size));
      pz[v] = h[i];
      const std::uint32_t j = mesh.triangles[k + std::size_t((v + 1) % 3)];
      edges[{std::min(i, j), std::max(i, j)}] += 1;
    }
    const long area = long(px[1] - px[0]) * (py[2] - py[0]) - long(py[1] - py[0]) * (px[2] - px[0]);
    EXPECT_GT(area, 0) << what << ": triangle " << k / 3 << " wound the other way or degenerate";
    doubledArea += area;
    for (int y = *std::min_element(py, py + 3); y <= *std::max_element(py, py + 3); ++y) {
      for (int x = *std::min_element(px, px + 3); x <= *std::max_element(px, px + 3); ++x) {
        if ((x + y) % 2 != 0) {
          continue;
        }
        const long w0 = long(px[2] - px[1]) * (y - py[1]) - long(py[2] - py[1]) * (x - px[1]);
        const long w1 = long(px[0] - px[2]) * (y - py[2]) - long(py[0] - py[2]) * (x - px[2]);
        const long w2 = long(px[1] - px[0]) * (y - py[0]) - long(py[1] - py[0]) * (x - px[0]);
        if (w0 < 0 || w1 < 0 || w2 < 0) {
          continue;
        }
        drawn[at(x, y, lattice)] = (double(w0) * pz[0] + double(w1) * pz[1] + double(w2) * pz[2]) / double(area);
      }
    }
  }
  EXPECT_EQ(doubledArea, 4L * n * n * 2) << what << ": the triangles do not tile the square once";
  // Conforming: an interior edge belongs to two triangles, a border edge to one.
  std::size_t borderEdges = 0;
  for (const auto& [e, count] : edges) {
    const int ux = int(e.first) % size, uy = int(e.first) / size, vx = int(e.second) % size, vy = int(e.second) / size;
    const bool border = (ux == vx && (ux == 0 || ux == n)) || (uy == vy && (uy == 0 || uy == n));
    EXPECT_EQ(count, border ? 1 : 2) << what << ": edge " << e.first << "-" << e.second << " (a T-junction)";
    borderEdges += border ? 1 : 0;
  }
  EXPECT_EQ(mesh.border.size(), 2 * borderEdges) << what;
  double worst = 0;
  for (int y = 0; y < lattice; ++y) {
    for (int x = (y % 2); x < lattice; x += 2) {
      const double d = drawn[at(x, y, lattice)];
      EXPECT_GT(d, -1e299) << what << ": point " << x << "," << y << " not covered";
      worst = std::max(worst, std::abs(d - fullSurface(h, size, x, y)));
    }
  }
  return worst;
}

std::vector<float> randomTile(int size, unsigned seed, double roughness) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<float> h(std::size_t(size) * std::size_t(size));
  for (int j = 0; j < size; ++j) {
    for (int i = 0; i < size; ++i) {
      // Smooth hills plus noise: the kind of ground that simplifies in parts.
      h[at(i, j, size)] =
          float(100 * std::sin(i * 0.11) * std::cos(j * 0.07) + roughness * noise(rng) * (i > size / 2 ? 1 : 0));
    }
  }
  return h;
}

} // namespace

TEST(Rtin, FitsOnlyWholePowerOfTwoTiles) {
  EXPECT_TRUE(rtin::fits(65, 65, 65));
  EXPECT_TRUE(rtin::fits(3, 3, 3));
  EXPECT_FALSE(rtin::fits(65, 40, 65)); // an edge tile
  EXPECT_FALSE(rtin::fits(64, 64, 64));
  EXPECT_FALSE(rtin::fits(2, 2, 2));
}

TEST(Rtin, EveryMeshIsConformingAndWithinItsTolerance) {
  for (const int size : {3, 5, 17, 65}) {
    for (const double roughness : {0.0, 2.0, 30.0}) {
      const auto h = randomTile(size, unsigned(size * 7 + int(roughness)), roughness);
      const auto errors = rtin::splitErrors(h.data(), size, 1.0);
      std::size_t previous = SIZE_MAX;
      for (const double tolerance : {0.0, 0.1, 0.5, 2.0, 8.0, 40.0, 1000.0}) {
        const std::string what = std::to_string(size) + " samples, roughness " + std::to_string(roughness) +
                                 ", tolerance " + std::to_string(tolerance);
        const auto mesh = rtin::extract(errors, size, tolerance);
        const double worst = checkMesh(h, size, mesh, what);
        EXPECT_LE(worst, tolerance + 1e-3) << what;
        EXPECT_LE(mesh.triangles.size(), previous) << what << ": a looser tolerance drew more";
        previous = mesh.triangles.size();
      }
      // At 0 the mesh is the full surface, merged only where it is planar.
      const auto exact = rtin::extract(errors, size, 0.0);
      EXPECT_LE(checkMesh(h, size, exact, "exact"), 1e-3);
      EXPECT_LE(exact.triangles.size(), 6u * std::size_t(size - 1) * std::size_t(size - 1));
    }
  }
}

// What the renderer draws for a band: the mesh, and 2 skirt triangles per border edge.
std::uint32_t drawn(const rtin::Mesh& mesh) { return std::uint32_t(mesh.triangles.size() / 3 + mesh.border.size()); }

TEST(Rtin, BandsAreTheLargestToleranceAtMostTheGivenOne) {
  EXPECT_EQ(rtin::bandFor(0.0), 0);
  EXPECT_EQ(rtin::bandFor(std::nan("")), 0);
  EXPECT_EQ(rtin::bandFor(-1.0), 0);
  EXPECT_EQ(rtin::bandFor(1e300), rtin::kBands - 1);
  for (int b = 1; b < rtin::kBands; ++b) {
    const double t = rtin::bandTolerance(b);
    EXPECT_EQ(t, std::ldexp(1.0, b - 8));
    EXPECT_EQ(rtin::bandFor(t), b);
    EXPECT_EQ(rtin::bandFor(std::nextafter(t, 0.0)), b - 1);
    EXPECT_EQ(rtin::bandFor(std::nextafter(t, 1e300)), b);
    // A split vertex of error exactly t is merged in band b: it is in band b - 1's mesh, not b's.
    EXPECT_EQ(rtin::bandBelow(t), b - 1);
    EXPECT_EQ(rtin::bandBelow(std::nextafter(t, 1e300)), b);
    EXPECT_EQ(rtin::bandBelow(double(std::nextafter(float(t), 1e30f))), b);
  }
  EXPECT_EQ(rtin::bandBelow(0.0), 0);
  EXPECT_EQ(rtin::bandBelow(-1.0), 0);
  EXPECT_EQ(rtin::bandBelow(std::nan("")), 0);
  EXPECT_EQ(rtin::bandBelow(double(std::numeric_limits<float>::denorm_min())), 0); // a float subnormal's error
  EXPECT_EQ(rtin::bandBelow(std::numeric_limits<double>::denorm_min()), 0);        // the double just under it is 0
  EXPECT_EQ(rtin::bandBelow(std::numeric_limits<double>::infinity()), rtin::kBands - 1);
}

TEST(Rtin, BandCountsAreWhatEachBandsMeshDraws) {
  for (const int size : {3, 5, 17, 65}) {
    for (const double roughness : {0.0, 2.0, 30.0}) {
      const auto h = randomTile(size, unsigned(size * 11 + int(roughness)), roughness);
      const auto errors = rtin::splitErrors(h.data(), size, 1.0);
      const rtin::BandTriangles counts = rtin::trianglesPerBand(errors, size);
      for (int b = 0; b < rtin::kBands; ++b) {
        EXPECT_EQ(counts[std::size_t(b)], drawn(rtin::extract(errors, size, rtin::bandTolerance(b))))
            << size << " samples, roughness " << roughness << ", band " << b;
      }
      // No four samples of these are coplanar: band 0 is the full grid.
      EXPECT_EQ(counts[0], 2u * (size - 1) * (size - 1) + 8u * (size - 1)) << size << " samples";
    }
  }
  // Errors exactly on the bands' tolerances: rounding every error up to
  // the next band's tolerance keeps each split's error at least its
  // children's (a monotone map), and a vertex whose error equals a
  // band's tolerance is not in that band's mesh.
  const int size = 33;
  auto errors = rtin::splitErrors(randomTile(size, 5, 30.0).data(), size, 0.01);
  for (float& e : errors) {
    if (e > 0) {
      const int b = rtin::bandFor(double(e));
      e = float(rtin::bandTolerance(rtin::bandTolerance(b) == double(e) ? b : std::min(b + 1, rtin::kBands - 1)));
    }
  }
  const rtin::BandTriangles counts = rtin::trianglesPerBand(errors, size);
  for (int b = 0; b < rtin::kBands; ++b) {
    EXPECT_EQ(counts[std::size_t(b)], drawn(rtin::extract(errors, size, rtin::bandTolerance(b)))) << "band " << b;
  }
  EXPECT_GT(counts[0], counts[rtin::kBands - 1]);
}

TEST(Rtin, PlanesCostTwoTrianglesAndTheScaleIsMetres) {
  const int size = 65;
  std::vector<float> h(std::size_t(size) * size);
  for (int j = 0; j < size; ++j) {
    for (int i = 0; i < size; ++i) {
      h[at(i, j, size)] = float(3 * i - 2 * j + 7); // a tilted plane
    }
  }
  EXPECT_EQ(rtin::extract(rtin::splitErrors(h.data(), size, 1.0), size, 0.0).triangles.size(), 6u);
  h[at(32, 32, size)] += 10; // one bump of 10 raw units, 0.1 m a unit
  const auto errors = rtin::splitErrors(h.data(), size, 0.1);
  EXPECT_NEAR(*std::max_element(errors.begin(), errors.end()), 1.0, 1e-4);
  EXPECT_EQ(rtin::extract(errors, size, 1.0).triangles.size(), 6u);
  EXPECT_GT(rtin::extract(errors, size, 0.99).triangles.size(), 6u);
}

TEST(Rtin, RealTilesStayWithinTheirToleranceAndSimplify) {
  PARTERRA_REQUIRE_DATA(n49, "srtm/N49W124.tif");
  const auto dir = std::filesystem::temp_directory_path() / ("parterra-rtin-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(datatools::buildStore({n49}, dir.string(), {}, {}).ok());
  auto store = TileStore::open(dir.string());
  ASSERT_TRUE(store.ok()) << store.error();
  int checked = 0;
  std::size_t full = 0, simplified = 0;
  for (const TileEntry& e : store->entries()) {
    if (e.key.level != store->grid().leafLevel() - 1 && e.key.level != 2) {
      continue;
    }
    auto tile = store->read(e.key);
    ASSERT_TRUE(tile.ok()) << tile.error();
    if (!rtin::fits(tile->size, tile->validX, tile->validY) || ++checked > 12) {
      continue;
    }
    std::vector<float> metres(tile->raw.size());
    for (std::size_t i = 0; i < metres.size(); ++i) {
      metres[i] = float(store->toMetres(tile->raw[i]));
    }
    const auto errors = rtin::splitErrors(tile->raw.data(), tile->size, store->manifest().heightScale);
    const rtin::BandTriangles counts = rtin::trianglesPerBand(errors, tile->size);
    for (int b = 0; b < rtin::kBands; b += 3) {
      EXPECT_EQ(counts[std::size_t(b)], drawn(rtin::extract(errors, tile->size, rtin::bandTolerance(b))))
          << e.key.str() << ", band " << b;
    }
    for (const double tolerance : {0.0, 1.0, 5.0}) {
      const auto mesh = rtin::extract(errors, tile->size, tolerance);
      EXPECT_LE(checkMesh(metres, tile->size, mesh, e.key.str()), tolerance + 1e-2) << e.key.str();
      (tolerance == 0.0 ? full : simplified) += tolerance == 1.0 || tolerance == 0.0 ? mesh.triangles.size() : 0;
    }
  }
  EXPECT_GT(checked, 4);
  EXPECT_LT(simplified, full) << "1 m of tolerance simplifies real tiles";
  std::filesystem::remove_all(dir);
}
