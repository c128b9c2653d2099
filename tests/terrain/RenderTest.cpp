// GL tests on OSMesa (llvmpipe): real stores rendered headless.

#include <datatools/Synth.h>
#include <datatools/Tiler.h>
#include <terrain/CameraPath.h>
#include <terrain/MeshBuilder.h>
#include <terrain/TileCache.h>
#include <terrain/gl/OffscreenContext.h>
#include <terrain/gl/Shading.h>
#include <terrain/gl/TerrainRenderer.h>

#include "TestSupport.h"

#include <glm/gtc/matrix_transform.hpp>

#include <set>

using namespace parterra::test;
using namespace terrain;

namespace {

constexpr int kWidth = 320, kHeight = 256;

struct Scene {
  std::unique_ptr<TileStore> store;
  std::unique_ptr<TileCache> cache;
  std::unique_ptr<gl::OffscreenContext> context;
  std::unique_ptr<gl::TerrainRenderer> renderer;
};

Scene makeScene(const std::string& storePath) {
  Scene s;
  auto store = TileStore::open(storePath);
  EXPECT_TRUE(store.ok()) << store.error();
  s.store = std::make_unique<TileStore>(std::move(*store));
  s.cache = std::make_unique<TileCache>(*s.store, CacheOptions{});
  auto context = gl::OffscreenContext::create(kWidth, kHeight);
  EXPECT_TRUE(context.ok()) << context.error();
  s.context = std::move(*context);
  auto renderer = gl::TerrainRenderer::create(s.context->gl(), *s.store, *s.cache, kWidth, kHeight);
  EXPECT_TRUE(renderer.ok()) << renderer.error();
  s.renderer = std::move(*renderer);
  return s;
}

Camera camera(glm::dvec3 eye, glm::dvec3 target) {
  Camera c;
  c.position = eye;
  c.target = target;
  c.width = kWidth;
  c.height = kHeight;
  c.nearPlane = 0.5;
  return c;
}

int levelsDrawn(const gl::FrameStats& s) {
  return static_cast<int>(std::count_if(s.tilesPerLevel.begin(), s.tilesPerLevel.end(), [](int n) { return n > 0; }));
}

std::size_t skyPixels(const gl::Image& image) {
  return static_cast<std::size_t>(std::count(image.depth.begin(), image.depth.end(), 0.0f));
}

class RenderTest : public ::testing::Test {
protected:
  static std::string n49() {
    static std::string path;
    if (path.empty()) {
      const auto west = dataDir() / "srtm/N49W124.tif", east = dataDir() / "srtm/N49W123.tif";
      if (!std::filesystem::exists(west)) {
        return "";
      }
      path = (std::filesystem::temp_directory_path() / ("parterra-render-n49-" + std::to_string(::getpid()))).string();
      std::filesystem::remove_all(path);
      auto r = datatools::buildStore({west.string(), east.string()}, path, {}, {});
      EXPECT_TRUE(r.ok()) << r.error();
    }
    return path;
  }
  // A low oblique view over N49 with every tile of it on the GPU, and its rendering set.
  struct Resident {
    Scene scene;
    Camera view;
    gl::RenderOptions options;
    RenderingSet set;
  };
  static Resident residentView() {
    Resident r{makeScene(n49()), camera({0, -40000, 9000}, {0, 20000, 500}), {}, {}};
    r.options.readDepth = true;
    r.scene.renderer->renderComplete(r.view, r.options);
    r.set = r.scene.renderer->selector().select(r.view, r.options.selection, {}, &r.scene.renderer->meshCounts());
    return r;
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    std::filesystem::remove_all(
        std::filesystem::temp_directory_path() / ("parterra-render-n49-" + std::to_string(::getpid())), ec);
  }
};

} // namespace

TEST_F(RenderTest, RendersTerrainWithValidDepthAndNoCracksBetweenLevels) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  Scene s = makeScene(n49());
  // Looking down at 45 degrees over the Coast Mountains: the view is all
  // terrain, so any sky pixel is a crack.
  gl::RenderOptions o;
  o.readDepth = true;
  o.selection.pixelThreshold = 2.0;
  gl::Image image;
  const auto stats = s.renderer->renderComplete(camera({0, -25000, 24000}, {0, 0, 1000}), o, &image);
  ASSERT_EQ(image.depth.size(), std::size_t(kWidth) * kHeight);
  EXPECT_GE(levelsDrawn(stats), 2) << "the view should mix LOD levels, or cracks cannot show";
  EXPECT_EQ(skyPixels(image), 0u) << "background pixels inside the terrain: cracks";
  for (const float d : image.depth) {
    ASSERT_GT(d, 0.0f);
    ASSERT_LE(d, 1.0f);
  }
  // Relief shading: not one flat colour.
  std::set<std::uint32_t> colours;
  for (std::size_t i = 0; i < image.rgba.size(); i += 4 * 97) {
    colours.insert(std::uint32_t(image.rgba[i]) << 16 | std::uint32_t(image.rgba[i + 1]) << 8 | image.rgba[i + 2]);
  }
  EXPECT_GT(colours.size(), 50u);
  EXPECT_EQ(stats.fetchPending, 0u);
}

TEST_F(RenderTest, HorizonViewShowsSkyAboveTerrainAndNothingIsWaitedFor) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  Scene s = makeScene(n49());
  gl::RenderOptions o;
  o.readDepth = true;
  // The very first frame: nothing is resident yet, nothing is drawn, nothing waits.
  gl::Image first;
  const auto cold = s.renderer->render(camera({0, -50000, 2500}, {0, 50000, 500}), o, &first);
  EXPECT_EQ(cold.triangles, 0);
  EXPECT_GT(cold.fetchPending, 0u);
  EXPECT_EQ(cold.fetchWaitMs, 0.0);
  gl::Image image;
  s.renderer->renderComplete(camera({0, -50000, 2500}, {0, 50000, 500}), o, &image);
  // Rows run top first: the bottom row is terrain, the top row sky.
  std::size_t bottomTerrain = 0, topSky = 0;
  for (int x = 0; x < kWidth; ++x) {
    bottomTerrain += image.depth[std::size_t(kHeight - 1) * kWidth + x] > 0 ? 1 : 0;
    topSky += image.depth[std::size_t(x)] == 0 ? 1 : 0;
  }
  EXPECT_EQ(bottomTerrain, std::size_t(kWidth));
  EXPECT_EQ(topSky, std::size_t(kWidth));
  // No background inside the silhouette: every column is terrain from the
  // bottom up to its highest terrain pixel.
  for (int x = 0; x < kWidth; ++x) {
    int top = kHeight;
    for (int y = kHeight - 1; y >= 0; --y) {
      if (image.depth[std::size_t(y) * kWidth + x] > 0) {
        top = y;
      }
    }
    for (int y = kHeight - 1; y > top; --y) {
      ASSERT_GT(image.depth[std::size_t(y) * kWidth + x], 0.0f) << "crack at column " << x << ", row " << y;
    }
  }
}

// The block mask of region-of-interest read-back, computed on the GPU,
// against the same mask computed here from the depth read back.
TEST_F(RenderTest, OccupancyMaskMarksExactlyTheBlocksWithDrawnPixels) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  Scene s = makeScene(n49());
  gl::RenderOptions o;
  o.readDepth = true;
  gl::Image image;
  s.renderer->renderComplete(camera({0, -50000, 2500}, {0, 50000, 500}), o, &image);
  auto cpuMask = [&](const ScreenRect& w, int block) {
    const int cols = (w.x1 - w.x0 + block - 1) / block, rows = (w.y1 - w.y0 + block - 1) / block;
    std::vector<std::uint8_t> mask(std::size_t(cols) * std::size_t(rows), 0);
    for (int y = w.y0; y < w.y1; ++y) {
      for (int x = w.x0; x < w.x1; ++x) {
        if (image.depth[std::size_t(y) * kWidth + std::size_t(x)] > 0) {
          mask[std::size_t((y - w.y0) / block) * std::size_t(cols) + std::size_t((x - w.x0) / block)] = 1;
        }
      }
    }
    return mask;
  };
  // The full frame, a window with partial blocks at odd offsets, a strip, and one pixel.
  for (const ScreenRect w : {ScreenRect{0, 0, kWidth, kHeight}, ScreenRect{37, 5, 301, 250},
                             ScreenRect{100, 0, 153, kHeight}, ScreenRect{200, 128, 201, 129}}) {
    for (const int block : {16, 24, 32}) {
      const auto gpu = s.renderer->occupancy(w, block);
      const auto cpu = cpuMask(w, block);
      EXPECT_EQ(gpu, cpu) << "window [" << w.x0 << "," << w.x1 << ")x[" << w.y0 << "," << w.y1 << "), block " << block;
    }
  }
  const auto full = s.renderer->occupancy({0, 0, kWidth, kHeight});
  const auto drawn = std::count(full.begin(), full.end(), std::uint8_t{1});
  EXPECT_GT(drawn, 0) << "terrain below the horizon";
  EXPECT_LT(drawn, std::ptrdiff_t(full.size())) << "sky above it";
  // Cleared only: nothing drawn anywhere.
  s.renderer->clear({0, 0, kWidth, kHeight});
  const auto none = s.renderer->occupancy({0, 0, kWidth, kHeight});
  EXPECT_EQ(std::count(none.begin(), none.end(), std::uint8_t{1}), 0);
  EXPECT_TRUE(s.renderer->occupancy({5, 5, 5, 9}).empty()) << "an empty window has no blocks";
}

TEST_F(RenderTest, CameraStraightDownSeesOnlyTerrain) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  Scene s = makeScene(n49());
  gl::RenderOptions o;
  o.readDepth = true;
  Camera down = camera({-20000, 10000, 9000}, {-20000, 10000, 0});
  down.up = {0, 1, 0};
  gl::Image image;
  const auto stats = s.renderer->renderComplete(down, o, &image);
  EXPECT_GT(stats.triangles, 0);
  EXPECT_EQ(skyPixels(image), 0u);
}

TEST_F(RenderTest, TwoMetresAboveAGeographicMosaicVerticesKeepMillimetrePrecision) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  Scene s = makeScene(n49());
  const TileStore& store = *s.store;
  const GeoFrame frame(store.manifest());
  // A leaf tile near the mosaic's north-east corner, 90 km from the origin.
  const int leaf = store.grid().leafLevel();
  const TileKey key{leaf, store.grid().tilesX(leaf) - 1, 0};
  auto tile = store.read(key);
  ASSERT_TRUE(tile.ok()) << tile.error();
  const auto mesh = s.renderer->meshBuilder().build(*tile);
  const double step = double(store.grid().step(leaf));
  const glm::dvec3 ground(mesh.origin);
  double worst = 0;
  double worstPixels = 0;
  int onScreen = 0;
  const auto p0 = frame.toMetric(double(store.grid().leafX(key)) + 3, 3, store.toMetres(tile->rawAt(3, 3)));
  // Looking south-east, slightly down, over the vertices checked below.
  Camera c = camera(glm::dvec3(p0[0], p0[1], p0[2] + 2.0), glm::dvec3(p0[0] + 300, p0[1] - 300, p0[2] - 15));
  const glm::dmat4 vp = c.projection() * c.view();
  const glm::mat4 mvp = glm::mat4(vp * glm::translate(glm::dmat4(1.0), mesh.origin));
  for (int j = 0; j < 16; ++j) {
    for (int i = 0; i < 16; ++i) {
      const auto ref =
          frame.toMetric(double(store.grid().leafX(key)) + i * step, j * step, store.toMetres(tile->rawAt(i, j)));
      const auto& vertex = mesh.vertices[std::size_t(j) * std::size_t(tile->validX) + std::size_t(i)];
      const float v[3] = {vertex.x, vertex.y, vertex.z};
      const glm::dvec3 rendered = mesh.origin + glm::dvec3(v[0], v[1], v[2]);
      worst = std::max(worst, glm::length(rendered - glm::dvec3(ref[0], ref[1], ref[2])));
      // On screen: float MVP of the float offset against double all the way.
      const glm::vec4 fclip = mvp * glm::vec4(v[0], v[1], v[2], 1.0f);
      const glm::dvec4 dclip = vp * glm::dvec4(ref[0], ref[1], ref[2], 1.0);
      const double dx = dclip.x / dclip.w, dy = dclip.y / dclip.w;
      if (dclip.w > c.nearPlane && std::abs(dx) <= 1 && std::abs(dy) <= 1) { // on screen
        const double fx = fclip.x / fclip.w;
        const double fy = fclip.y / fclip.w;
        worstPixels = std::max(worstPixels, std::hypot((fx - dx) * 0.5 * kWidth, (fy - dy) * 0.5 * kHeight));
        ++onScreen;
      }
    }
  }
  EXPECT_LT(worst, 0.005) << "metres between the uploaded vertex and the double-precision position";
  EXPECT_GT(onScreen, 10);
  EXPECT_LT(worstPixels, 0.05) << "screen jitter, pixels, 2 m above the ground";
  EXPECT_GT(glm::length(ground), 80000.0) << "the test tile should lie far from the frame origin";
}

TEST_F(RenderTest, CompactMeshKeepsNormalsAndSharesItsIndices) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  Scene s = makeScene(n49());
  const TileStore& store = *s.store;
  const GeoFrame frame(store.manifest());
  const int leaf = store.grid().leafLevel();
  const TileKey key{leaf, 3, 2};
  auto tile = store.read(key);
  ASSERT_TRUE(tile.ok()) << tile.error();
  const auto mesh = s.renderer->meshBuilder().build(*tile);
  const int vx = tile->validX, vy = tile->validY;
  ASSERT_EQ(mesh.vertices.size(), std::size_t(vx) * vy + 2 * std::size_t(vx + vy - 2)) << "grid and skirt ring";
  const double step = double(store.grid().step(leaf));
  auto at = [&](int i, int j) {
    const auto q = frame.toMetric(double(store.grid().leafX(key)) + i * step,
                                  double(store.grid().leafY(key)) + j * step, store.toMetres(tile->rawAt(i, j)));
    return glm::dvec3(q[0], q[1], q[2]);
  };
  double worstDegrees = 0;
  for (int j = 1; j + 1 < vy; ++j) {
    for (int i = 1; i + 1 < vx; ++i) {
      const glm::dvec3 ref = glm::normalize(glm::cross(at(i + 1, j) - at(i - 1, j), at(i, j - 1) - at(i, j + 1)));
      const glm::dvec3 packed(MeshBuilder::unpackNormal(mesh.vertices[std::size_t(j) * vx + i].normal));
      const double cosine = glm::dot(ref, packed) / glm::length(packed);
      worstDegrees = std::max(worstDegrees, std::acos(std::min(cosine, 1.0)) * 180.0 / M_PI);
      EXPECT_EQ(mesh.vertices[std::size_t(j) * vx + i].height, float(store.toMetres(tile->rawAt(i, j))));
    }
  }
  EXPECT_LT(worstDegrees, 0.25) << "10-bit normals against double precision";
  // The shared triangles: every cell twice, every skirt quad twice (one face), all inside the vertex array.
  const auto indices = MeshBuilder::indices(vx, vy);
  EXPECT_EQ(std::int64_t(indices.size() / 3), s.renderer->selector().table().at(key).triangles);
  EXPECT_LT(*std::max_element(indices.begin(), indices.end()), mesh.vertices.size());
  // The GPU holds a position a vertex and a colour texel a grid sample.
  EXPECT_EQ(s.renderer->selector().table().at(key).bytes,
            mesh.vertices.size() * 3 * sizeof(float) + std::size_t(vx) * vy * sizeof(std::uint32_t));
}

TEST_F(RenderTest, NeighboursShadeTheirSharedEdgeAlike) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  Scene s = makeScene(n49());
  const TileStore& store = *s.store;
  const int leaf = store.grid().leafLevel();
  auto read = [&](const TileKey& k) {
    auto t = store.read(k);
    EXPECT_TRUE(t.ok()) << t.error();
    return std::make_shared<const Tile>(std::move(*t));
  };
  auto around = [&](const TileKey& k) {
    return MeshBuilder::Neighbours{read(MeshBuilder::neighbourKey(k, 0)), read(MeshBuilder::neighbourKey(k, 1)),
                                   read(MeshBuilder::neighbourKey(k, 2)), read(MeshBuilder::neighbourKey(k, 3))};
  };
  const TileKey a{leaf, 3, 2}, b{leaf, 4, 2}; // b is a's east neighbour, both inside the mosaic
  const auto ta = read(a), tb = read(b);
  const int vx = ta->validX, vy = ta->validY;
  ASSERT_EQ(vx, store.grid().tileSize + 1);
  ASSERT_EQ(tb->validY, vy);
  const MeshBuilder& meshes = s.renderer->meshBuilder();
  const auto ma = meshes.build(*ta, around(a)), mb = meshes.build(*tb, around(b));
  EXPECT_EQ(ma.missing, 0u);
  EXPECT_EQ(mb.missing, 0u);
  int differ = 0;
  for (int j = 0; j < vy; ++j) {
    const auto& ea = ma.vertices[std::size_t(j) * vx + std::size_t(vx - 1)]; // a's east edge
    const auto& wb = mb.vertices[std::size_t(j) * std::size_t(tb->validX)];  // b's west edge
    EXPECT_EQ(ea.normal, wb.normal) << "row " << j;
    EXPECT_EQ(ea.height, wb.height);
  }
  // So are the colours baked from them: no seam between the tiles' textures.
  const auto& levels = store.manifest().levelStats;
  const auto ca = gl::shadeSamples(ma, vx, vy, levels.front().minHeight, levels.front().maxHeight);
  const auto cb = gl::shadeSamples(mb, tb->validX, vy, levels.front().minHeight, levels.front().maxHeight);
  for (int j = 0; j < vy; ++j) {
    EXPECT_EQ(ca[std::size_t(j) * vx + std::size_t(vx - 1)], cb[std::size_t(j) * std::size_t(tb->validX)])
        << "row " << j;
  }
  // Alone, each tile falls back to one-sided differences on its edges, and
  // says which neighbours it lacked.
  const auto alone = meshes.build(*ta);
  EXPECT_EQ(alone.missing, 15u);
  for (int j = 0; j < vy; ++j) {
    differ += alone.vertices[std::size_t(j) * vx + std::size_t(vx - 1)].normal !=
              ma.vertices[std::size_t(j) * vx + std::size_t(vx - 1)].normal;
  }
  EXPECT_GT(differ, vy / 2);
  // Interior normals do not depend on the neighbours.
  EXPECT_EQ(alone.vertices[std::size_t(10) * vx + 10].normal, ma.vertices[std::size_t(10) * vx + 10].normal);
}

TEST_F(RenderTest, FarTerrain200KilometresAwayKeepsItsDepthOrder) {
  ScratchDir dir;
  datatools::SynthOptions o;
  o.size = 2049;
  o.spacing = 120; // 245 km across
  ASSERT_TRUE(datatools::synthesize(dir / "dem.tif", o, {}).ok());
  ASSERT_TRUE(datatools::buildStore({dir / "dem.tif"}, dir / "store", {}, {}).ok());
  Scene s = makeScene(dir / "store");
  const auto& mb = s.store->manifest().metricBounds;
  // 2 m above the southern edge (near its lowest ground), looking north along the whole terrain.
  const double h = s.store->manifest().levelStats.back().maxHeight;
  Camera c = camera({0, mb[1] + 100, h + 2.0}, {0, mb[4], h});
  gl::RenderOptions ro;
  ro.readDepth = true;
  gl::Image image;
  s.renderer->renderComplete(c, ro, &image);
  // Distance along the view axis from reversed-Z depth: near / depth.
  double farthest = 0;
  for (const float d : image.depth) {
    if (d > 0) {
      farthest = std::max(farthest, c.nearPlane / d);
    }
  }
  EXPECT_GT(farthest, 150000.0) << "terrain far away must not be clipped or collapse to the sky's depth";
  // Depth still orders: a higher row of a column never holds nearer terrain
  // than the silhouette's bottom. Check the centre column is farther upwards.
  const int x = kWidth / 2;
  double previous = 0;
  int ordered = 0, rows = 0;
  for (int y = kHeight - 1; y >= 0; --y) { // from the bottom row up
    const float d = image.depth[std::size_t(y) * kWidth + x];
    if (d <= 0) {
      continue;
    }
    const double dist = c.nearPlane / d;
    ordered += dist + 1.0 >= previous ? 1 : 0;
    ++rows;
    previous = std::max(previous, dist);
  }
  EXPECT_GT(rows, 20);
  EXPECT_GT(ordered, rows * 8 / 10) << "distance should mostly grow towards the horizon";
}

TEST_F(RenderTest, FlatSeaTilesAreDrawnCoarseWithZeroError) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N57E011.hgt");
  ScratchDir dir;
  ASSERT_TRUE(datatools::buildStore({hgt}, dir / "store", {}, {}).ok());
  Scene s = makeScene(dir / "store");
  const auto& mb = s.store->manifest().metricBounds;
  gl::RenderOptions o;
  const auto stats = s.renderer->renderComplete(camera({mb[0] + 20000, mb[1] + 5000, 3000}, {0, 0, 0}), o);
  const auto set = s.renderer->selector().select(camera({mb[0] + 20000, mb[1] + 5000, 3000}, {0, 0, 0}), o.selection);
  int coarseFlat = 0;
  for (const auto& t : set.tiles) {
    const auto* e = s.store->find(t.key);
    if (t.key.level < s.store->grid().leafLevel() && e->error == 0.0f) {
      EXPECT_EQ(e->minHeight, e->maxHeight) << t.key.str();
      ++coarseFlat;
    }
  }
  EXPECT_GT(coarseFlat, 0) << "flat sea needs no refinement";
  EXPECT_GT(stats.triangles, 0);
}

TEST_F(RenderTest, OutOfCoreBudgetsHoldAndEveryFetchedTileArrives) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  auto store = TileStore::open(n49());
  ASSERT_TRUE(store.ok()) << store.error();
  CacheOptions co;
  co.budgetBytes = 3 * 2 * 264 * 1024; // three decoded tiles of the 74, with their split errors
  co.storage = StorageModel{140e6, 0.002};
  co.dropPageCache = true;
  TileCache cache(*store, co);
  auto context = gl::OffscreenContext::create(kWidth, kHeight);
  ASSERT_TRUE(context.ok()) << context.error();
  auto renderer = gl::TerrainRenderer::create((*context)->gl(), *store, cache, kWidth, kHeight);
  ASSERT_TRUE(renderer.ok()) << renderer.error();
  gl::RenderOptions o;
  o.gpuBudgetBytes = 24ull << 20; // about 6 of the 74 meshes
  const auto path = CameraPath::builtin("flyover", store->manifest());
  ASSERT_TRUE(path.ok());
  std::int64_t drawn = 0;
  for (int f = 0; f < 24; ++f) {
    const auto s = (*renderer)->render(path->at(f / 23.0, kWidth, kHeight), o);
    EXPECT_LE(s.gpuBytes, o.gpuBudgetBytes) << "frame " << f;
    EXPECT_LE(s.ramBytes, co.budgetBytes) << "frame " << f;
    EXPECT_EQ(s.fetchWaitMs, 0.0);
    drawn += s.triangles;
    cache.waitIdle(); // the loaders keep up with this test's frames, whatever the machine's speed
  }
  EXPECT_GT(drawn, 0);
  // Holding the last view, every tile it wants arrives.
  const Camera last = path->at(1.0, kWidth, kHeight);
  std::size_t pending = 1;
  for (int f = 0; f < 300 && pending > 0; ++f) {
    pending = (*renderer)->render(last, o).fetchPending;
    cache.waitIdle();
  }
  EXPECT_EQ(pending, 0u);
  EXPECT_TRUE(cache.errors().empty());
  // More tiles went through the pool than it can hold: the budgets were tight.
  EXPECT_GT(cache.stats().loads, 3) << "evictions " << cache.stats().evictions;
}

// Selection costs each tile by what it draws: with the renderer's mesh
// counts, the set's triangles are the triangles the frame drew, exactly.
TEST_F(RenderTest, TheRenderingSetCostsEachTileByWhatItsMeshDraws) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  Scene s = makeScene(n49());
  const Camera view = camera({0, -40000, 9000}, {0, 20000, 500});
  for (const double threshold : {0.5, 1.0, 4.0}) {
    gl::RenderOptions o;
    o.selection.pixelThreshold = threshold;
    const FrameStats drawn = s.renderer->renderComplete(view, o);
    const RenderingSet set = s.renderer->selector().select(view, o.selection, {}, &s.renderer->meshCounts());
    const RenderingSet grids = s.renderer->selector().select(view, o.selection);
    ASSERT_EQ(set.tiles.size(), grids.tiles.size()) << "the counts change the costs, not the tiles";
    EXPECT_EQ(set.triangles, drawn.triangles) << threshold << " px";
    EXPECT_LT(2 * set.triangles, grids.triangles) << threshold << " px";
    std::int64_t sum = 0;
    for (const RenderTile& t : set.tiles) {
      ASSERT_NE(s.renderer->meshCounts().find(t.key), nullptr) << t.key.str() << " was drawn but not counted";
      sum += t.triangles;
    }
    EXPECT_EQ(sum, set.triangles);
  }
  // Full grids: the index's counts, as before.
  gl::RenderOptions full;
  full.adaptiveMeshes = false;
  const FrameStats drawn = s.renderer->renderComplete(view, full);
  EXPECT_EQ(s.renderer->selector().select(view, full.selection).triangles, drawn.triangles);
}

// 256-cell tiles have 67,073 vertices: their adaptive meshes need 32-bit
// indices (16-bit ones wrapped around and drew other vertices).
TEST_F(RenderTest, AdaptiveMeshesOfLargeTilesDrawTheirOwnVertices) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  const auto path = std::filesystem::temp_directory_path() / ("parterra-render-256-" + std::to_string(::getpid()));
  std::filesystem::remove_all(path);
  datatools::TilerOptions big;
  big.tileSize = 256;
  ASSERT_TRUE(datatools::buildStore({west}, path.string(), big, {}).ok());
  {
    Scene s = makeScene(path.string());
    ASSERT_EQ(s.store->grid().tileSize, 256);
    const Camera view = camera({0, -40000, 9000}, {0, 20000, 500});
    gl::RenderOptions full, adaptive;
    full.adaptiveMeshes = false;
    gl::Image grids, meshes;
    const auto f = s.renderer->renderComplete(view, full, &grids);
    const auto a = s.renderer->renderComplete(view, adaptive, &meshes);
    EXPECT_LT(a.triangles, f.triangles);
    EXPECT_EQ(s.renderer->selector().select(view, adaptive.selection, {}, &s.renderer->meshCounts()).triangles,
              a.triangles);
    EXPECT_GT(imageError(meshes, grids).psnr, 30.0) << "the meshes draw the tiles' own surface";
    EXPECT_LT(skyPixels(meshes), skyPixels(grids) + std::size_t(kWidth));
  }
  std::filesystem::remove_all(path);
}

TEST_F(RenderTest, AdaptiveMeshesDrawFewerTrianglesAndLookLikeTheFullGrids) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  Scene s = makeScene(n49());
  const Camera view = camera({0, -40000, 9000}, {0, 20000, 500});
  auto frame = [&](bool adaptive, double threshold, gl::Image& image) {
    gl::RenderOptions o;
    o.adaptiveMeshes = adaptive;
    o.selection.pixelThreshold = threshold;
    return s.renderer->renderComplete(view, o, &image);
  };
  gl::Image reference, full, adaptive, exact;
  frame(false, 0.0, reference);
  const auto f = frame(false, 1.0, full);
  const auto a = frame(true, 1.0, adaptive);
  const auto e = frame(true, 0.0, exact);
  // Same tiles, simplified within the threshold's slack: far fewer triangles.
  EXPECT_EQ(a.tiles, f.tiles);
  EXPECT_LT(2 * a.triangles, f.triangles) << a.triangles << " against " << f.triangles;
  EXPECT_GT(a.triangles, 0);
  gl::Image coarser;
  const auto c = frame(false, 2.0, coarser);
  std::printf(
      "1 px: full %lld triangles %.1f dB, adaptive %lld triangles %.1f dB; full at 2 px %lld triangles %.1f dB\n",
      static_cast<long long>(f.triangles), imageError(full, reference).psnr, static_cast<long long>(a.triangles),
      imageError(adaptive, reference).psnr, static_cast<long long>(c.triangles), imageError(coarser, reference).psnr);
  // On the speed-error frontier beyond the full grids: fewer triangles than
  // they draw at 2 px, for an image nearer the full resolution, and within
  // 2 dB of their 1 px image.
  EXPECT_LT(a.triangles, c.triangles);
  EXPECT_GT(imageError(adaptive, reference).psnr, imageError(coarser, reference).psnr);
  EXPECT_GT(imageError(adaptive, reference).psnr, imageError(full, reference).psnr - 2.0);
  EXPECT_LT(skyPixels(adaptive), skyPixels(reference) + std::size_t(kWidth)); // no holes: a row of pixels at most
  // At 0 px the adaptive meshes merge only exactly planar ground: the full surface.
  EXPECT_LE(e.triangles, frame(false, 0.0, reference).triangles);
  EXPECT_GT(imageError(exact, reference).psnr, 50.0);
}

// fill = "fragments": an occlusion query per tile counts the fragments that
// passed the depth test. Every terrain pixel passed at least once, and
// nearest-first drawing keeps a pixel from passing many times.
TEST_F(RenderTest, EachTilesFragmentsCountWhatItsDrawingFilled) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  auto [s, view, o, set] = residentView();
  const ScreenRect full{0, 0, kWidth, kHeight};
  s.renderer->clear(full);
  const gl::DrawStats plain = s.renderer->draw(view, set.tiles, full, o);
  EXPECT_EQ(plain.fragments, -1) << "not measured unless asked";
  EXPECT_TRUE(plain.tileFragments.empty());
  o.measureFill = true;
  s.renderer->clear(full);
  const gl::DrawStats measured = s.renderer->draw(view, set.tiles, full, o);
  const gl::Image image = s.renderer->readBack(full, true);
  ASSERT_EQ(measured.tileFragments.size(), std::size_t(measured.tiles));
  std::int64_t sum = 0, rectangles = 0;
  std::set<std::size_t> seen;
  for (const auto& [index, passed] : measured.tileFragments) {
    ASSERT_LT(index, set.tiles.size()) << "a tile of the set";
    EXPECT_TRUE(seen.insert(index).second) << "each tile measured once";
    const RenderTile& t = set.tiles[index];
    const long long rect = terrain::intersect(t.rect, full).area();
    EXPECT_LE(passed, rect) << t.key.str() << " filled beyond its rectangle";
    sum += passed;
    rectangles += rect;
  }
  EXPECT_EQ(sum, measured.fragments);
  const auto terrainPixels = std::int64_t(kWidth) * kHeight - std::int64_t(skyPixels(image));
  EXPECT_GE(measured.fragments, terrainPixels);
  EXPECT_LE(measured.fragments, 2 * terrainPixels);
  EXPECT_LT(measured.fragments, rectangles * 3 / 4) << "rectangles count more than is filled";
  // A window fills only its own pixels.
  const ScreenRect strip{0, 0, kWidth / 4, kHeight};
  s.renderer->clear(strip);
  EXPECT_LT(s.renderer->draw(view, set.tiles, strip, o).fragments, measured.fragments / 2);
}

TEST_F(RenderTest, TilesCutBetweenTintsDrawEachRunInItsOwnAndEveryTriangleOnce) {
  // The viewer's preview of sort-last with tiles in parts (tile_parts):
  // a tile cut between ranks is drawn run by run, each in its rank's tint.
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  const Resident r = residentView();
  ASSERT_GT(r.set.tiles.size(), 10u);
  const ScreenRect full{0, 0, kWidth, kHeight};
  auto drawWith = [&](const gl::RenderOptions::Tints& tints, gl::DrawStats* stats = nullptr) {
    gl::RenderOptions tinted = r.options;
    tinted.tints = [&](const std::vector<RenderTile>&) { return tints; };
    r.scene.renderer->clear(full);
    const gl::DrawStats drawn = r.scene.renderer->draw(r.view, r.set.tiles, full, tinted);
    if (stats != nullptr) {
      *stats = drawn;
    }
    return r.scene.renderer->readBack(full, true);
  };
  const std::size_t n = r.set.tiles.size();
  auto whole = [&](int tint) {
    gl::RenderOptions::Tints t;
    t.perTile.assign(n, tint);
    return t;
  };
  auto cutInTwo = [&](int first, int second) {
    gl::RenderOptions::Tints t;
    t.parts = 16;
    t.cuts.assign(n, {{5, first}, {16, second}});
    return t;
  };
  gl::DrawStats asWhole, asCut;
  const gl::Image red = drawWith(whole(0), &asWhole), blue = drawWith(whole(1));
  const gl::Image redInParts = drawWith(cutInTwo(0, 0), &asCut), mixed = drawWith(cutInTwo(0, 1));
  EXPECT_EQ(asCut.triangles, asWhole.triangles) << "the runs cover each tile once";
  EXPECT_EQ(asCut.tiles, asWhole.tiles) << "a tile drawn in runs is one tile";
  EXPECT_EQ(redInParts.rgba, red.rgba) << "runs in one tint draw the whole tile's pixels";
  EXPECT_EQ(redInParts.depth, red.depth);
  EXPECT_EQ(mixed.depth, red.depth);
  EXPECT_NE(mixed.rgba, red.rgba) << "the second runs are not in the first tint";
  EXPECT_NE(mixed.rgba, blue.rgba) << "the first runs are not in the second";
}
