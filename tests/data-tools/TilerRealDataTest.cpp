// The tiler on the real DEMs in $PARTERRA_DATA.

#include <datatools/StoreTools.h>
#include <datatools/Tiler.h>
#include <terrain/GeoFrame.h>
#include <terrain/TileStore.h>

#include "RasterFiles.h"
#include "TestSupport.h"
#include "TileSurface.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <queue>
#include <set>
#include <string>
#include <unordered_map>

#include <tiny_gltf.h>

using namespace parterra::test;
using terrain::TileKey;
using terrain::TileStore;

namespace {

TileStore build(const std::vector<std::string>& inputs, const std::string& out, const datatools::TilerOptions& o = {}) {
  auto r = datatools::buildStore(inputs, out, o, {});
  EXPECT_TRUE(r.ok()) << r.error();
  auto s = TileStore::open(out);
  EXPECT_TRUE(s.ok()) << s.error();
  return std::move(*s);
}

void expectVerified(const TileStore& s) {
  const auto report = datatools::verifyStore(s, 2, {});
  EXPECT_EQ(report.failures, 0);
  for (const auto& p : report.problems) {
    ADD_FAILURE() << p;
  }
  EXPECT_EQ(report.tilesChecked, static_cast<std::int64_t>(s.entries().size()));
}

// Calls visit(x, y, e) for every leaf sample under tile `k`, (x, y) its leaf
// offset in the tile and e its distance to the triangulated surface the tile
// draws (cells split NW-SE), metres.
template <class Visit> void sampleErrors(const TileStore& s, const Raster& leaf, const TileKey& k, Visit visit) {
  const auto& g = s.grid();
  auto tile = s.read(k);
  EXPECT_TRUE(tile.ok());
  const std::int64_t step = g.step(k.level);
  const std::int64_t x0 = g.leafX(k), y0 = g.leafY(k);
  for (std::int64_t y = y0; y <= std::min<std::int64_t>(y0 + g.tileSize * step, g.height - 1); ++y) {
    for (std::int64_t x = x0; x <= std::min<std::int64_t>(x0 + g.tileSize * step, g.width - 1); ++x) {
      const double surface = surfaceAt(*tile, g.tileSize, step, x - x0, y - y0);
      visit(x - x0, y - y0, std::abs(leaf.at(int(x), int(y)) - surface) * std::abs(s.manifest().heightScale));
    }
  }
}

// Largest distance between the leaf samples under tile `k` and the surface it draws.
double trueError(const TileStore& s, const Raster& leaf, const TileKey& k) {
  double worst = 0;
  sampleErrors(s, leaf, k, [&](std::int64_t, std::int64_t, double e) { worst = std::max(worst, e); });
  return worst;
}

} // namespace

TEST(TilerRealData, MosaicLeafLevelExportsBackToEveryValidSourceSample) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  PARTERRA_REQUIRE_DATA(east, "srtm/N49W123.tif");
  ScratchDir dir;
  const TileStore s = build({west, east}, dir / "n49");
  EXPECT_EQ(s.manifest().width, 2401); // the shared column appears once
  EXPECT_EQ(s.manifest().height, 1201);
  EXPECT_EQ(s.manifest().frame, terrain::FrameKind::Geographic);
  EXPECT_NEAR(s.manifest().sourceBounds[0], -124.0, 1e-9);
  EXPECT_NEAR(s.manifest().sourceBounds[2], -122.0, 1e-9);
  auto exported = datatools::exportLevel(s, s.grid().leafLevel(), dir / "leaf.tif", false, {});
  ASSERT_TRUE(exported.ok()) << exported.error();
  const Raster leaf = readRaster(dir / "leaf.tif");
  ASSERT_EQ(leaf.width, 2401);
  ASSERT_EQ(leaf.height, 1201);
  const Raster w = readRaster(west), e = readRaster(east);
  EXPECT_NEAR(leaf.geoTransform[0], w.geoTransform[0], 1e-9);
  EXPECT_NEAR(leaf.geoTransform[3], w.geoTransform[3], 1e-9);
  std::size_t compared = 0, voids = 0;
  for (const auto& [src, ox] : {std::pair{&w, 0}, std::pair{&e, 1200}}) {
    for (int y = 0; y < src->height; ++y) {
      for (int x = 0; x < src->width; ++x) {
        const double v = src->at(x, y);
        if (v == src->nodata) {
          ++voids;
          continue;
        }
        ASSERT_EQ(leaf.at(ox + x, y), v) << "sample " << x << "," << y << " of source at offset " << ox;
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 2'800'000u);
  EXPECT_GT(voids, 60'000u);
  // Every void of the mosaic was filled and counted once (the shared column's
  // voids are filled from the neighbour where it is valid).
  EXPECT_GT(s.manifest().filledVoids, 59'000u);
  EXPECT_LE(s.manifest().filledVoids, voids);
  expectVerified(s);
}

TEST(TilerRealData, VoidsAreFilledWithinTheRangeOfTheirValidNeighbours) {
  PARTERRA_REQUIRE_DATA(alps, "srtm/N46E008.tif");
  ScratchDir dir;
  const TileStore s = build({alps}, dir / "alps");
  const Raster src = readRaster(alps);
  EXPECT_EQ(s.manifest().filledVoids, 103'743u); // 7.2 % of the tile
  ASSERT_TRUE(datatools::exportLevel(s, s.grid().leafLevel(), dir / "leaf.tif", false, {}).ok());
  const Raster leaf = readRaster(dir / "leaf.tif");
  // Label 8-connected voids; each filled value lies within the range of the
  // valid samples that border its void.
  const int w = src.width, h = src.height;
  std::vector<int> label(std::size_t(w) * h, -1);
  int components = 0;
  std::size_t checked = 0;
  for (int start = 0; start < w * h; ++start) {
    if (src.values[start] != src.nodata || label[start] >= 0) {
      continue;
    }
    std::vector<int> members;
    double lo = 1e30, hi = -1e30;
    std::queue<int> todo;
    todo.push(start);
    label[start] = components;
    while (!todo.empty()) {
      const int p = todo.front();
      todo.pop();
      members.push_back(p);
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = p % w + dx, y = p / w + dy;
          if (x < 0 || y < 0 || x >= w || y >= h) {
            continue;
          }
          const int q = y * w + x;
          if (src.values[q] == src.nodata) {
            if (label[q] < 0) {
              label[q] = components;
              todo.push(q);
            }
          } else {
            lo = std::min(lo, src.values[q]);
            hi = std::max(hi, src.values[q]);
          }
        }
      }
    }
    for (int p : members) {
      ASSERT_GE(leaf.values[p], lo) << "void sample " << p % w << "," << p / w;
      ASSERT_LE(leaf.values[p], hi) << "void sample " << p % w << "," << p / w;
      ++checked;
    }
    ++components;
  }
  EXPECT_EQ(checked, 103'743u);
  EXPECT_GT(components, 10);
  EXPECT_GE(s.manifest().levelStats.back().minHeight, 187.0f - 1e-3f);
  EXPECT_LE(s.manifest().levelStats.back().maxHeight, 4173.0f + 1e-3f);
}

TEST(TilerRealData, PugetSoundHeightmapAt160mSpacingAndDecimetreHeights) {
  PARTERRA_REQUIRE_DATA(ps, "puget_sound/ps_height_1k.png");
  ScratchDir dir;
  datatools::TilerOptions o;
  o.source.spacing = 160;
  o.source.heightScale = 0.1;
  const TileStore s = build({ps}, dir / "ps", o);
  const auto& m = s.manifest();
  EXPECT_EQ(m.frame, terrain::FrameKind::Unreferenced);
  EXPECT_EQ(m.sampleType, terrain::SampleType::UInt16);
  EXPECT_EQ(m.width, 1025);
  EXPECT_NEAR(m.levelStats.back().maxHeight, 4379.8, 0.01); // Mt Rainier
  EXPECT_NEAR(m.levelStats.back().minHeight, 0.0, 1e-6);
  EXPECT_NEAR(m.metricBounds[3] - m.metricBounds[0], 1024 * 160.0, 1e-6); // 163.84 km
  EXPECT_NEAR(m.metricBounds[4] - m.metricBounds[1], 1024 * 160.0, 1e-6);
  EXPECT_EQ(m.filledVoids, 0u);
  expectVerified(s);
}

TEST(TilerRealData, EverestIsTheHighestSample) {
  PARTERRA_REQUIRE_DATA(everest, "srtm/N27E086.hgt");
  ScratchDir dir;
  const TileStore s = build({everest}, dir / "everest");
  EXPECT_EQ(s.manifest().levelStats.back().maxHeight, 8840.0f);
  EXPECT_EQ(s.manifest().levelStats.front().maxHeight, 8840.0f); // the root stands for the full data
  // The highest leaf sample sits at 86.925E 27.988N.
  float best = -1e9f;
  std::array<double, 2> where{};
  const terrain::GeoFrame frame(s.manifest());
  for (const auto& e : s.entries()) {
    if (e.key.level != s.grid().leafLevel() || e.maxHeight < 8840.0f) {
      continue;
    }
    auto t = s.read(e.key);
    ASSERT_TRUE(t.ok());
    for (int j = 0; j < t->validY; ++j) {
      for (int i = 0; i < t->validX; ++i) {
        if (t->rawAt(i, j) > best) {
          best = t->rawAt(i, j);
          where = frame.sourceXY(double(s.grid().leafX(e.key) + i), double(s.grid().leafY(e.key) + j));
        }
      }
    }
  }
  EXPECT_EQ(best, 8840.0f);
  EXPECT_NEAR(where[0], 86.925, 0.002);
  EXPECT_NEAR(where[1], 27.988, 0.002);
  expectVerified(s);
}

TEST(TilerRealData, SouthernHemisphereTileHasCorrectBounds) {
  PARTERRA_REQUIRE_DATA(canberra, "srtm/S36E149.tif");
  ScratchDir dir;
  const TileStore s = build({canberra}, dir / "s36");
  const auto& b = s.manifest().sourceBounds;
  EXPECT_NEAR(b[0], 149.0, 1e-9);
  EXPECT_NEAR(b[1], -36.0, 1e-9);
  EXPECT_NEAR(b[2], 150.0, 1e-9);
  EXPECT_NEAR(b[3], -35.0, 1e-9);
  EXPECT_NEAR(s.manifest().frameOrigin[0], -35.5, 1e-9);
  // North is +y in the ENU frame, also south of the equator.
  const auto& mb = s.manifest().metricBounds;
  EXPECT_NEAR(mb[4] - mb[1], 111'000, 1'000); // one degree of latitude
  EXPECT_NEAR(mb[3] - mb[0], 91'000, 1'500);  // one degree of longitude at 35.5S
  EXPECT_EQ(s.manifest().levelStats.back().minHeight, 7.0f);
  EXPECT_EQ(s.manifest().levelStats.back().maxHeight, 1604.0f);
}

TEST(TilerRealData, MostlySeaTileHasCorrectBoundsAndFlatSeaTilesHaveZeroError) {
  PARTERRA_REQUIRE_DATA(kattegat, "srtm/N57E011.hgt");
  ScratchDir dir;
  const TileStore s = build({kattegat}, dir / "n57");
  const auto& b = s.manifest().sourceBounds;
  EXPECT_NEAR(b[0], 11.0, 1e-9);
  EXPECT_NEAR(b[1], 57.0, 1e-9);
  EXPECT_NEAR(b[2], 12.0, 1e-9);
  EXPECT_NEAR(b[3], 58.0, 1e-9);
  EXPECT_EQ(s.manifest().levelStats.back().minHeight, -6.0f);
  EXPECT_EQ(s.manifest().levelStats.back().maxHeight, 163.0f);
  int flatParents = 0;
  for (const auto& e : s.entries()) {
    if (e.minHeight == 0.0f && e.maxHeight == 0.0f) {
      EXPECT_EQ(e.error, 0.0f) << "flat sea tile " << e.key.str();
      flatParents += e.key.level < s.grid().leafLevel() ? 1 : 0;
    }
  }
  EXPECT_GE(flatParents, 1);
  expectVerified(s);
}

TEST(TilerRealData, GeometricErrorIsTheTrueDeviationAndGrowsUpTheTree) {
  PARTERRA_REQUIRE_DATA(everest, "srtm/N27E086.hgt");
  ScratchDir dir;
  const TileStore s = build({everest}, dir / "everest");
  const Raster leaf = readRaster(everest);
  int checked = 0;
  for (const auto& e : s.entries()) {
    if (e.key.level == s.grid().leafLevel()) {
      EXPECT_EQ(e.error, 0.0f);
      continue;
    }
    const double actual = trueError(s, leaf, e.key);
    EXPECT_LE(actual, e.error + 1e-3) << "tile " << e.key.str();
    // One block holds the whole tile: the error is exact (or its children's,
    // when that is larger).
    double children = 0;
    for (int c = 0; c < 4; ++c) {
      const auto* child = s.find(e.key.child(c));
      children = std::max(children, child != nullptr ? double(child->error) : 0.0);
    }
    EXPECT_NEAR(e.error, std::max(actual, children), 1e-3) << "tile " << e.key.str();
    EXPECT_GT(e.error, 0.0f);
    ++checked;
    for (int c = 0; c < 4; ++c) {
      const auto* child = s.find(e.key.child(c));
      if (child != nullptr) {
        EXPECT_GE(e.error, child->error);
      }
    }
  }
  // Every tile above the leaves: 1 + 4 + 9 + 25 + 100 of a 1201^2 store in 64-cell tiles.
  int above = 0;
  for (int l = 0; l < s.grid().leafLevel(); ++l) {
    above += s.grid().tilesX(l) * s.grid().tilesY(l);
  }
  EXPECT_EQ(s.grid().tileSize, 64);
  EXPECT_EQ(checked, above);
  EXPECT_EQ(above, 1 + 4 + 9 + 25 + 100);
  // The coarse levels of the Himalaya are far from the data.
  EXPECT_GT(s.manifest().levelStats.front().maxError, 500.0f);
}

TEST(TilerRealData, QuadrantErrorsBoundEachQuadrantAndAreTight) {
  PARTERRA_REQUIRE_DATA(everest, "srtm/N27E086.hgt");
  ScratchDir dir;
  const TileStore s = build({everest}, dir / "everest");
  const Raster leaf = readRaster(everest);
  int tighter = 0, quadrants = 0, edges = 0;
  for (const auto& e : s.entries()) {
    if (e.key.level == s.grid().leafLevel()) {
      for (int q = 0; q < 4; ++q) {
        EXPECT_EQ(e.quadrantErrorMetres(q), 0.0);
      }
      continue;
    }
    const std::int64_t half = std::int64_t{s.grid().tileSize} * s.grid().step(e.key.level) / 2;
    // Quadrants q whose closed area (child q's) holds leaf offset (x, y).
    auto holds = [&](int q, std::int64_t x, std::int64_t y) {
      return ((q & 1) != 0 ? x >= half : x <= half) && ((q >> 1) != 0 ? y >= half : y <= half);
    };
    std::array<double, 4> actual{};
    sampleErrors(s, leaf, e.key, [&](std::int64_t x, std::int64_t y, double err) {
      double bound = 0;
      for (int q = 0; q < 4; ++q) {
        if (holds(q, x, y)) {
          bound = std::max(bound, e.quadrantErrorMetres(q));
          actual[std::size_t(q)] = std::max(actual[std::size_t(q)], err);
        }
      }
      ASSERT_LE(err, bound + 1e-3) << "tile " << e.key.str() << " sample " << x << "," << y;
    });
    double largest = 0;
    for (int q = 0; q < 4; ++q) {
      const auto* child = s.find(e.key.child(q));
      const double floor = std::max(actual[std::size_t(q)], child != nullptr ? double(child->error) : 0.0);
      // Exact up to the code's 1/255 of the tile's error, and never below the child's.
      EXPECT_LE(e.quadrantErrorMetres(q), floor + e.error / 255.0 + 1e-3) << e.key.str() << " quadrant " << q;
      if (child != nullptr) {
        EXPECT_GE(e.quadrantErrorMetres(q), double(child->error)) << e.key.str() << " quadrant " << q;
      } else {
        EXPECT_EQ(e.quadrantErrorMetres(q), 0.0) << e.key.str() << " quadrant " << q << " holds no data";
        ++edges;
      }
      largest = std::max(largest, e.quadrantErrorMetres(q));
      tighter += e.quadrantErrorMetres(q) < 0.9 * e.error ? 1 : 0;
      ++quadrants;
    }
    EXPECT_EQ(largest, double(e.error)) << e.key.str();
  }
  // Mountains are not alike everywhere: many quadrants are well below their tile's error.
  EXPECT_GT(tighter, quadrants / 4) << tighter << " of " << quadrants;
  EXPECT_GT(edges, 0) << "tiles at the data's edge";
}

TEST(TilerRealData, SmallMemoryBudgetGivesTheSameStoreInManyBlocks) {
  PARTERRA_SKIP_MEMORY_BUDGET_UNDER_ASAN();
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  PARTERRA_REQUIRE_DATA(east, "srtm/N49W123.tif");
  ScratchDir dir;
  const TileStore whole = build({west, east}, dir / "whole");
  datatools::TilerOptions small;
  small.memoryBytes = 140ull << 20; // blocks of 1024 or 512 cells
  // Progress comes one call at a time, never backwards, and names the void
  // filling of the blocks read ahead too, not only the first's.
  std::atomic<bool> inside{false};
  bool overlapped = false;
  double last = 0.0;
  bool backwards = false;
  std::set<std::string> filling; // "block K/N" of each block whose voids were filled
  const datatools::Progress progress = [&](double fraction, const std::string& stage) {
    overlapped = overlapped || inside.exchange(true);
    backwards = backwards || fraction < last;
    last = std::max(last, fraction);
    if (const auto at = stage.find(": filling "); at != std::string::npos) {
      filling.insert(stage.substr(0, at));
    }
    inside = false;
  };
  auto report = datatools::buildStore({west, east}, dir / "blocks", small, progress);
  ASSERT_TRUE(report.ok()) << report.error();
  EXPECT_GT(report->blocks, 4);
  EXPECT_FALSE(overlapped) << "two progress calls at once";
  EXPECT_FALSE(backwards);
  EXPECT_GT(filling.size(), 1u) << "only the first block's void filling was reported";
  auto blocks = TileStore::open(dir / "blocks");
  ASSERT_TRUE(blocks.ok()) << blocks.error();
  ASSERT_EQ(blocks->entries().size(), whole.entries().size());
  EXPECT_EQ(blocks->manifest().filledVoids, whole.manifest().filledVoids);
  for (const auto& e : whole.entries()) {
    const auto* other = blocks->find(e.key);
    ASSERT_NE(other, nullptr);
    EXPECT_EQ(other->checksum, e.checksum) << "tile " << e.key.str();
    // Inside a block errors are exact; above the blocks they are bounds.
    if (e.key.level >= report->blockLevel) {
      EXPECT_EQ(other->error, e.error) << "tile " << e.key.str();
    } else {
      EXPECT_GE(other->error, e.error) << "tile " << e.key.str();
      for (int q = 0; q < 4; ++q) { // bounds too, quadrant by quadrant
        EXPECT_GE(other->quadrantErrorMetres(q), e.quadrantErrorMetres(q) - e.error / 255.0 - 1e-3)
            << "tile " << e.key.str() << " quadrant " << q;
      }
    }
    EXPECT_EQ(other->minHeight, e.minHeight);
    EXPECT_EQ(other->maxHeight, e.maxHeight);
    EXPECT_EQ(other->filledVoids, e.filledVoids);
  }
  expectVerified(*blocks);
}

TEST(TilerRealData, ErrorNeverFallsBelowAChildsWithSmallTiles) {
  // With 16-cell tiles a coarse grid often misses a zig-zag its children
  // draw: the exact parent error is then raised to the children's.
  PARTERRA_REQUIRE_DATA(canberra, "srtm/S36E149.tif");
  PARTERRA_REQUIRE_DATA(kattegat, "srtm/N57E011.hgt");
  ScratchDir dir;
  datatools::TilerOptions o;
  o.tileSize = 16;
  for (const auto& [input, name] : {std::pair{canberra, "s36"}, std::pair{kattegat, "n57"}}) {
    const TileStore s = build({input}, dir / name, o);
    for (const auto& e : s.entries()) {
      for (int c = 0; e.key.level < s.grid().leafLevel() && c < 4; ++c) {
        const auto* child = s.find(e.key.child(c));
        if (child != nullptr) {
          ASSERT_GE(e.error, child->error) << e.key.str();
        }
      }
    }
    expectVerified(s);
  }
}

TEST(TilerRealData, EveryCodecAndTileSizeMakesAValidStore) {
  PARTERRA_REQUIRE_DATA(canberra, "srtm/S36E149.tif");
  ScratchDir dir;
  for (const auto codec : {terrain::Codec::None, terrain::Codec::Lz4, terrain::Codec::Zstd}) {
    for (const int size : {64, 512}) {
      datatools::TilerOptions o;
      o.codec = codec;
      o.tileSize = size;
      const std::string out = dir / ("s-" + terrain::toString(codec) + "-" + std::to_string(size));
      const TileStore s = build({canberra}, out, o);
      EXPECT_EQ(s.manifest().codec, codec);
      EXPECT_EQ(s.manifest().tileSize, size);
      expectVerified(s);
    }
  }
}

namespace {

// Every band of an image, and its georeference.
struct Image {
  int width = 0, height = 0;
  std::vector<std::vector<double>> bands;
  std::array<double, 6> geoTransform{};
  bool georeferenced = false;
  std::array<double, 3> at(int x, int y) const {
    const std::size_t i = std::size_t(y) * width + x;
    return {bands[0][i], bands[std::min<std::size_t>(1, bands.size() - 1)][i],
            bands[std::min<std::size_t>(2, bands.size() - 1)][i]};
  }
};

Image readImage(const std::string& path) {
  GDALAllRegister();
  Image out;
  std::unique_ptr<GDALDataset> ds(GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!ds) {
    return out;
  }
  out.width = ds->GetRasterXSize();
  out.height = ds->GetRasterYSize();
  out.georeferenced = ds->GetGeoTransform(out.geoTransform.data()) == CE_None && ds->GetSpatialRef() != nullptr;
  for (int b = 1; b <= ds->GetRasterCount(); ++b) {
    std::vector<double> v(std::size_t(out.width) * out.height);
    if (ds->GetRasterBand(b)->RasterIO(GF_Read, 0, 0, out.width, out.height, v.data(), out.width, out.height,
                                       GDT_Float64, 0, 0, nullptr) != CE_None) {
      return {};
    }
    out.bands.push_back(std::move(v));
  }
  return out;
}

} // namespace

// relief through gdaldem: a georeferenced PNG (its .aux.xml) or GeoTIFF of
// the store's CRS, a geographic store at true ground aspect (N49W124 at lat
// 49.5: 0.65 as wide as tall), the sea at 0 m blue as the renderer draws it
// (the Strait of Georgia came out green), hillshade and multidirectional as
// one grey band moved by the sun, color-relief in the user's colours; an
// unreferenced store (Puget Sound) square and without a georeference.
TEST(TilerRealData, ReliefIsGdaldemsOverTheStoreAtTrueGroundAspect) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  PARTERRA_REQUIRE_DATA(puget, "puget_sound/ps_height_1k.png");
  ScratchDir dir;
  ASSERT_EQ(runTile("build -q " + quote(west) + " -o " + quote(dir / "n49w124")).exitCode, 0);
  auto store = terrain::TileStore::open(dir / "n49w124");
  ASSERT_TRUE(store.ok()) << store.error();
  const std::string relief = "relief --level 3 " + quote(dir / "n49w124") + " ";
  ASSERT_EQ(runTile(relief + quote(dir / "tinted.png")).exitCode, 0);
  ASSERT_TRUE(std::filesystem::exists(dir / "tinted.png.aux.xml"));
  const Image tinted = readImage(dir / "tinted.png");
  ASSERT_EQ(tinted.bands.size(), 3u);
  const int samples = static_cast<int>(store->grid().samplesX(3));
  EXPECT_NEAR(double(tinted.width) / tinted.height, std::cos(49.5 * 3.14159265358979 / 180), 0.01);
  EXPECT_EQ(tinted.height, samples);
  ASSERT_TRUE(tinted.georeferenced);
  // Level 3 takes every 4th leaf sample: its pixels are 4 leaf pixels, the first centred on leaf sample 0.
  const auto step = store->grid().step(3);
  EXPECT_NEAR(tinted.geoTransform[0], -124.0 - 0.5 * double(step) / 1200, 1e-9);
  EXPECT_NEAR(tinted.geoTransform[3], 50.0 + 0.5 * double(step) / 1200, 1e-9);
  EXPECT_NEAR(tinted.geoTransform[1] * tinted.width, double(samples * step) / 1200, 1e-6);
  // The sea (a level-3 sample at 0 m or below) is blue, the highest land is not.
  int seaX = -1, seaY = -1, peakX = 0, peakY = 0;
  double peak = -1e9;
  for (int y = 0; y < samples; y += 3) {
    for (int x = 0; x < samples; x += 3) {
      const double h = store->heightAt(double(x * step), double(y * step)).value();
      if (h <= 0 && seaX < 0 && x > 4 && y > 4) {
        seaX = x;
        seaY = y;
      }
      if (h > peak) {
        peak = h;
        peakX = x;
        peakY = y;
      }
    }
  }
  ASSERT_GE(seaX, 0);
  const auto pixel = [&](const Image& im, int x, int y) { return im.at(x * im.width / samples, y); };
  const auto sea = pixel(tinted, seaX, seaY);
  EXPECT_GT(sea[2], sea[0] + 30) << "sea at " << seaX << ", " << seaY;
  EXPECT_GT(sea[2], sea[1] + 20);
  const auto land = pixel(tinted, peakX, peakY);
  EXPECT_FALSE(land[2] > land[0] + 30 && land[2] > land[1] + 20) << "the peak is not sea-blue";
  // Hillshade: one band, and the sun moves the light.
  ASSERT_EQ(runTile(relief + "--mode hillshade --azimuth 90 " + quote(dir / "east.tif")).exitCode, 0);
  ASSERT_EQ(runTile(relief + "--mode hillshade --azimuth 270 " + quote(dir / "west.tif")).exitCode, 0);
  ASSERT_EQ(runTile(relief + "--mode multidirectional " + quote(dir / "multi.tif")).exitCode, 0);
  const Image east = readImage(dir / "east.tif"), westLit = readImage(dir / "west.tif");
  ASSERT_EQ(east.bands.size(), 1u);
  EXPECT_TRUE(east.georeferenced);
  EXPECT_EQ(readImage(dir / "multi.tif").bands.size(), 1u);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < east.bands[0].size(); ++i) {
    differ += std::abs(east.bands[0][i] - westLit.bands[0][i]) > 40 ? 1 : 0;
  }
  EXPECT_GT(differ, east.bands[0].size() / 10) << "a sun from the east lights other slopes than one from the west";
  // color-relief in the user's colours: 0 m red, 3000 m blue.
  std::ofstream(dir / "mine.clr") << "0 255 0 0\n3000 0 0 255\n";
  ASSERT_EQ(
      runTile(relief + "--mode color-relief --color-file " + quote(dir / "mine.clr") + " " + quote(dir / "mine.png"))
          .exitCode,
      0);
  const auto red = pixel(readImage(dir / "mine.png"), seaX, seaY);
  EXPECT_EQ(red[0], 255);
  EXPECT_EQ(red[1], 0);
  EXPECT_EQ(red[2], 0);
  // An unreferenced store: square pixels, no georeference to write.
  ASSERT_EQ(
      runTile("build -q " + quote(puget) + " --spacing 160 --height-scale 0.1 -o " + quote(dir / "puget")).exitCode, 0);
  ASSERT_EQ(runTile("relief --level 2 " + quote(dir / "puget") + " " + quote(dir / "puget.png")).exitCode, 0);
  const Image square = readImage(dir / "puget.png");
  EXPECT_EQ(square.width, square.height);
  EXPECT_FALSE(square.georeferenced);
  EXPECT_FALSE(std::filesystem::exists(dir / "puget.png.aux.xml"));
}

namespace {

// The triangles of a .glb's one primitive, in its positions' frame.
struct GlbMesh {
  std::vector<std::array<double, 3>> positions, normals;
  std::vector<std::uint32_t> indices;
  tinygltf::Value extras;
};

template <typename T> std::vector<T> accessorData(const tinygltf::Model& m, int accessor, int components) {
  const auto& a = m.accessors[std::size_t(accessor)];
  const auto& v = m.bufferViews[std::size_t(a.bufferView)];
  const unsigned char* p = m.buffers[std::size_t(v.buffer)].data.data() + v.byteOffset + a.byteOffset;
  std::vector<T> out(a.count * std::size_t(components));
  std::memcpy(out.data(), p, out.size() * sizeof(T));
  return out;
}

GlbMesh loadGlb(const std::string& path) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string error, warning;
  GlbMesh out;
  if (!loader.LoadBinaryFromFile(&model, &error, &warning, path) || model.meshes.size() != 1) {
    ADD_FAILURE() << path << ": " << error;
    return out;
  }
  const auto& prim = model.meshes[0].primitives.at(0);
  const auto xyz = accessorData<float>(model, prim.attributes.at("POSITION"), 3);
  const auto n = accessorData<float>(model, prim.attributes.at("NORMAL"), 3);
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
    out.positions.push_back({xyz[i], xyz[i + 1], xyz[i + 2]});
    out.normals.push_back({n[i], n[i + 1], n[i + 2]});
  }
  out.indices = accessorData<std::uint32_t>(model, prim.indices, 1);
  out.extras = model.asset.extras;
  return out;
}

// The largest vertical distance of the leaf samples in [c0, c1] x [r0, r1]
// from the mesh (the triangle under each sample in x, y), and how many
// samples no triangle covers.
std::pair<double, int> worstSample(const GlbMesh& mesh, const terrain::TileStore& store, int c0, int r0, int c1,
                                   int r1) {
  constexpr double cell = 250; // metres, the triangles' bins
  double x0 = 1e300, y0 = 1e300;
  for (const auto& p : mesh.positions) {
    x0 = std::min(x0, p[0]), y0 = std::min(y0, p[1]);
  }
  std::unordered_map<long long, std::vector<std::size_t>> bins;
  auto key = [&](double x, double y) {
    return (long long)std::floor((x - x0) / cell) * 1000003LL + (long long)std::floor((y - y0) / cell);
  };
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    double lx = 1e300, hx = -1e300, ly = 1e300, hy = -1e300;
    for (int k = 0; k < 3; ++k) {
      const auto& p = mesh.positions[mesh.indices[t + std::size_t(k)]];
      lx = std::min(lx, p[0]), hx = std::max(hx, p[0]), ly = std::min(ly, p[1]), hy = std::max(hy, p[1]);
    }
    for (double x = lx; x < hx + cell; x += cell) {
      for (double y = ly; y < hy + cell; y += cell) {
        bins[key(std::min(x, hx), std::min(y, hy))].push_back(t);
      }
    }
  }
  const terrain::GeoFrame frame(store.manifest());
  double worst = 0;
  int uncovered = 0;
  for (int row = r0; row <= r1; ++row) {
    for (int col = c0; col <= c1; ++col) {
      const auto p = frame.toMetric(col, row, store.heightAt(col, row).value());
      double best = 1e300, bestViolation = 1e300;
      for (const std::size_t t : bins[key(p[0], p[1])]) {
        const auto& a = mesh.positions[mesh.indices[t]];
        const auto& b = mesh.positions[mesh.indices[t + 1]];
        const auto& c = mesh.positions[mesh.indices[t + 2]];
        const double det = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1]);
        if (std::abs(det) < 1e-12) {
          continue;
        }
        const double u = ((b[1] - c[1]) * (p[0] - c[0]) + (c[0] - b[0]) * (p[1] - c[1])) / det;
        const double v = ((c[1] - a[1]) * (p[0] - c[0]) + (a[0] - c[0]) * (p[1] - c[1])) / det;
        const double w = 1 - u - v;
        const double violation = -std::min({u, v, w});
        if (violation < bestViolation) {
          bestViolation = violation;
          best = std::abs(u * a[2] + v * b[2] + w * c[2] - p[2]);
        }
      }
      if (bestViolation > 1e-3) {
        ++uncovered;
      } else {
        worst = std::max(worst, best);
      }
    }
  }
  return {worst, uncovered};
}

} // namespace

// export-mesh: every leaf sample inside the bounds lies within the error of
// the exported surface (vertically, in the store's frame: the Earth's
// curvature counted), at several bounds; a larger error takes fewer
// triangles; the normals are unit vectors and the georeference is in the
// asset's extras.
TEST(TilerRealData, ExportMeshHoldsEveryLeafSampleWithinTheError) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  ScratchDir dir;
  ASSERT_EQ(runTile("build -q " + quote(west) + " -o " + quote(dir / "n49w124")).exitCode, 0);
  auto store = terrain::TileStore::open(dir / "n49w124");
  ASSERT_TRUE(store.ok()) << store.error();
  std::int64_t lastTriangles = std::numeric_limits<std::int64_t>::max();
  for (const double error : {2.0, 20.0, 200.0}) {
    // Mountains and sea, 0.25 x 0.2 degrees: leaf samples 300..600 x 420..660.
    const std::string glb = dir / ("e" + std::to_string(int(error)) + ".glb");
    const auto r = runTile("export-mesh -q " + quote(dir / "n49w124") + " " + quote(glb) + " --error " +
                           std::to_string(error) + " --bounds -123.75,49.45,-123.5,49.65");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const GlbMesh mesh = loadGlb(glb);
    ASSERT_FALSE(mesh.indices.empty());
    const auto [worst, uncovered] = worstSample(mesh, *store, 300, 420, 600, 660);
    EXPECT_EQ(uncovered, 0) << "error " << error;
    EXPECT_LE(worst, error + 0.01) << "error " << error;
    if (error >= 20) { // at 2 m the curvature bound (1.5 m over a leaf tile) leaves little to use
      EXPECT_GT(worst, 0.05 * error) << "error " << error << ": the mesh should use the error it is given";
    }
    const auto triangles = static_cast<std::int64_t>(mesh.indices.size() / 3);
    EXPECT_LT(triangles, lastTriangles) << "a larger error takes fewer triangles";
    lastTriangles = triangles;
    for (const auto& n : mesh.normals) {
      ASSERT_NEAR(std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1.0, 1e-3);
    }
    ASSERT_TRUE(mesh.extras.Has("crs_wkt"));
    EXPECT_NE(mesh.extras.Get("crs_wkt").Get<std::string>().find("WGS 84"), std::string::npos);
    EXPECT_EQ(mesh.extras.Get("frame").Get<std::string>(), "geographic-enu");
    // The georeference's arrays are arrays of numbers, the manifest's.
    const tinygltf::Value& gt = mesh.extras.Get("geotransform");
    ASSERT_TRUE(gt.IsArray());
    ASSERT_EQ(gt.ArrayLen(), 6u);
    for (int k = 0; k < 6; ++k) {
      EXPECT_EQ(gt.Get(k).GetNumberAsDouble(), store->manifest().geoTransform[std::size_t(k)]) << k;
    }
    ASSERT_TRUE(mesh.extras.Get("frame_origin").IsArray());
    EXPECT_EQ(mesh.extras.Get("frame_origin").ArrayLen(), 3u);
    ASSERT_EQ(mesh.extras.Get("source_bounds").ArrayLen(), 4u);
  }
  // The whole store: each tile is read about once, its neighbours included
  // (they were read just before it), not once per neighbour (5 reads a tile).
  const auto whole =
      runTile("export-mesh -q " + quote(dir / "n49w124") + " " + quote(dir / "whole.glb") + " --error 50");
  ASSERT_EQ(whole.exitCode, 0) << whole.output;
  long long triangles = 0, vertices = 0, tiles = 0, read = 0;
  int level = 0;
  const auto at = whole.output.find(": ");
  ASSERT_NE(at, std::string::npos) << whole.output;
  ASSERT_EQ(std::sscanf(whole.output.c_str() + at + 2,
                        "%lld triangles, %lld vertices from %lld tiles (levels up to %d; %lld tiles read", &triangles,
                        &vertices, &tiles, &level, &read),
            5)
      << whole.output;
  EXPECT_GT(tiles, 50);
  EXPECT_LE(read, 2 * tiles) << whole.output;
  // Refusals name what is wrong, and leave nothing.
  const std::string mesh = "export-mesh " + quote(dir / "n49w124") + " " + quote(dir / "x.glb");
  EXPECT_NE(runTile(mesh + " --error 1 --bounds 10,10,11,11").output.find("lie outside the store"), std::string::npos);
  EXPECT_NE(runTile(mesh + " --error 1 --bounds -123,49").output.find("four finite numbers"), std::string::npos);
  EXPECT_NE(runTile(mesh + " --error 0").output.find("--error"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.glb"));
}

// The Khronos glTF validator (npm gltf-validator, through
// scenarios/validate-gltf.js) finds no error in export-mesh's files, whole
// and cut by bounds. It needs node and the npm module (PARTERRA_GLTF_VALIDATOR:
// a folder holding node_modules/gltf-validator); the CI machine reaches only
// the Debian archive, which has no such package, so there it is skipped.
TEST(TilerRealData, ExportedMeshesPassTheKhronosValidator) {
  PARTERRA_REQUIRE_DATA(east, "srtm/N49W123.tif");
  const std::string validate = "node " + quote(std::string(PARTERRA_SOURCE_DIR) + "/scenarios/validate-gltf.js");
  if (runCommand(validate + " --available").exitCode != 0) {
    GTEST_SKIP() << "gltf-validator not installed (npm install gltf-validator; PARTERRA_GLTF_VALIDATOR=that folder)";
  }
  ScratchDir dir;
  ASSERT_EQ(runTile("build -q " + quote(east) + " -o " + quote(dir / "store")).exitCode, 0);
  std::string files;
  for (const std::string args : {"--error 30", "--error 5 --bounds -122.9,49.1,-122.6,49.3"}) {
    const std::string glb = dir / ("m" + std::to_string(files.size()) + ".glb");
    const auto r = runTile("export-mesh -q " + quote(dir / "store") + " " + quote(glb) + " " + args);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    files += " " + quote(glb);
  }
  const auto checked = runCommand(validate + files);
  EXPECT_EQ(checked.exitCode, 0) << checked.output;
  EXPECT_NE(checked.output.find(": 0 errors"), std::string::npos) << checked.output;
  std::printf("%s", checked.output.c_str());
}
