// LOD selection and culling on the real N49 mosaic.

#include <datatools/Tiler.h>
#include <terrain/GeoFrame.h>
#include <terrain/LodSelector.h>
#include <terrain/Rtin.h>
#include <terrain/TileStore.h>

#include "TestSupport.h"
#include "TileSurface.h"

#include <map>
#include <optional>

using namespace parterra::test;
using namespace terrain;

namespace {

class LodSelectorTest : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    const auto west = dataDir() / "srtm/N49W124.tif", east = dataDir() / "srtm/N49W123.tif";
    if (!std::filesystem::exists(west) || !std::filesystem::exists(east)) {
      return;
    }
    dir_ = std::filesystem::temp_directory_path() / ("parterra-lod-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    auto r = datatools::buildStore({west.string(), east.string()}, (dir_ / "n49").string(), {}, {});
    ASSERT_TRUE(r.ok()) << r.error();
    auto s = TileStore::open((dir_ / "n49").string());
    ASSERT_TRUE(s.ok()) << s.error();
    selector_.emplace(TileTable::fromStore(*s));
    store_.emplace(std::move(*s));
  }
  static void TearDownTestSuite() {
    selector_.reset();
    store_.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  void SetUp() override {
    if (!selector_) {
      if (inCi()) {
        FAIL() << "real test data missing in CI (set PARTERRA_DATA)";
      }
      GTEST_SKIP() << "real test data missing (set PARTERRA_DATA)";
    }
  }

  // Looking north over the Strait of Georgia towards the Coast Mountains.
  static Camera oblique() {
    Camera c;
    c.position = {-10000, -60000, 2500};
    c.target = {0, 0, 800};
    return c;
  }
  static const LodSelector& selector() { return *selector_; }
  static const TileStore& store() { return *store_; }
  static const TileGrid& grid() { return selector_->table().grid(); }

  static bool isAncestorOrSelf(const TileKey& a, const TileKey& b) {
    if (a.level > b.level) {
      return false;
    }
    const int shift = b.level - a.level;
    return (b.x >> shift) == a.x && (b.y >> shift) == a.y;
  }

  // Every leaf tile whose box meets the frustum lies under exactly one drawn
  // tile, and no drawn tile lies under another.
  static void expectExactCover(const RenderingSet& set, const Camera& camera) {
    const Frustum frustum(camera);
    for (std::size_t i = 0; i < set.tiles.size(); ++i) {
      for (std::size_t j = 0; j < set.tiles.size(); ++j) {
        if (i != j) {
          ASSERT_FALSE(isAncestorOrSelf(set.tiles[i].key, set.tiles[j].key))
              << set.tiles[i].key.str() << " overlaps " << set.tiles[j].key.str();
        }
      }
    }
    const int leaf = grid().leafLevel();
    int visibleLeaves = 0;
    for (int y = 0; y < grid().tilesY(leaf); ++y) {
      for (int x = 0; x < grid().tilesX(leaf); ++x) {
        const TileKey k{leaf, x, y};
        if (!frustum.intersects(selector().table().at(k).bounds)) {
          continue;
        }
        ++visibleLeaves;
        int covering = 0;
        for (const auto& t : set.tiles) {
          covering += isAncestorOrSelf(t.key, k) ? 1 : 0;
        }
        EXPECT_EQ(covering, 1) << "visible leaf " << k.str();
      }
    }
    EXPECT_GT(visibleLeaves, 0);
  }

private:
  static inline std::filesystem::path dir_;
  static inline std::optional<LodSelector> selector_;
  static inline std::optional<TileStore> store_;
};

} // namespace

TEST_F(LodSelectorTest, CullsEverythingBehindTheCamera) {
  Camera away = oblique();
  away.position = {0, -200000, 2000}; // 145 km south of the mosaic's edge ...
  away.target = {0, -300000, 2000};   // ... looking further south
  const auto set = selector().select(away, {});
  EXPECT_TRUE(set.tiles.empty());
  EXPECT_EQ(set.triangles, 0);
  const auto sky = selector().select(Camera{{0, 0, 5000}, {0, 0, 10000}, {0, 1, 0}}, {});
  EXPECT_TRUE(sky.tiles.empty()) << "looking straight up from above the highest peak";
}

TEST_F(LodSelectorTest, DrawsOnlyTilesThatMeetTheFrustum) {
  const Camera c = oblique();
  const auto set = selector().select(c, {});
  ASSERT_FALSE(set.tiles.empty());
  const Frustum f(c);
  for (const auto& t : set.tiles) {
    EXPECT_TRUE(f.intersects(selector().table().at(t.key).bounds)) << t.key.str();
    EXPECT_FALSE(t.rect.empty()) << t.key.str();
    EXPECT_GE(t.rect.x0, 0);
    EXPECT_LE(t.rect.x1, c.width);
    EXPECT_LE(t.rect.y1, c.height);
  }
  // Tiles east of the camera's view stay out: the frustum is 45 degrees high
  // and 55 degrees wide, and the far east of the mosaic lies beyond it.
  EXPECT_LT(set.tiles.size(), std::size_t(grid().tileCount()));
}

TEST_F(LodSelectorTest, CoversTheVisibleTerrainExactlyOnce) {
  for (const double threshold : {0.5, 1.0, 4.0}) {
    SelectionOptions o;
    o.pixelThreshold = threshold;
    expectExactCover(selector().select(oblique(), o), oblique());
  }
  Camera down;
  down.position = {20000, 10000, 30000};
  down.target = {20000, 10000, 0};
  down.up = {0, 1, 0}; // straight down
  expectExactCover(selector().select(down, {}), down);
}

TEST_F(LodSelectorTest, HonoursTheErrorThreshold) {
  for (const double threshold : {0.5, 1.0, 2.0, 8.0}) {
    SelectionOptions o;
    o.pixelThreshold = threshold;
    const auto set = selector().select(oblique(), o);
    EXPECT_FALSE(set.budgetLimited);
    double largest = 0, largestLeaf = 0;
    for (const auto& t : set.tiles) {
      largest = std::max(largest, t.screenError);
      if (t.key.level < grid().leafLevel()) {
        EXPECT_LE(t.screenError, threshold) << t.key.str();
        EXPECT_NEAR(t.screenError, selector().screenError(oblique(), t.key), 1e-9);
      } else {
        largestLeaf = std::max(largestLeaf, t.screenError);
      }
    }
    ASSERT_FALSE(set.tiles.empty());
    // The set reports the largest error it draws, and only a leaf (no finer
    // data to refine to) may draw more than the threshold.
    EXPECT_DOUBLE_EQ(set.maxScreenError, largest);
    EXPECT_LE(set.maxScreenError, std::max(threshold, largestLeaf));
  }
}

TEST_F(LodSelectorTest, NoLeafSampleInViewShowsMoreThanTheThreshold) {
  // Brute force: every leaf sample in view under a drawn tile, its height
  // against the tile's surface there -- its adaptive mesh at the tile's whole
  // tolerance where it has one -- as the angle the two points subtend at the
  // eye, in pixels.
  const TileGrid& g = grid();
  const Manifest& m = store().manifest();
  const GeoFrame frame(m);
  std::vector<float> leaf(std::size_t(g.width) * std::size_t(g.height));
  for (const TileEntry& e : store().entries()) {
    if (e.key.level != g.leafLevel()) {
      continue;
    }
    auto tile = store().read(e.key);
    ASSERT_TRUE(tile.ok()) << tile.error();
    for (int j = 0; j < tile->validY; ++j) {
      for (int i = 0; i < tile->validX; ++i) {
        leaf[std::size_t(g.leafY(e.key) + j) * std::size_t(g.width) + std::size_t(g.leafX(e.key) + i)] =
            tile->rawAt(i, j);
      }
    }
  }
  auto metric = [&](std::int64_t x, std::int64_t y, double raw) {
    const auto p = frame.toMetric(double(x), double(y), raw * m.heightScale + m.heightOffset);
    return glm::dvec3(p[0], p[1], p[2]);
  };
  Camera high = oblique();
  high.position.z = 12000;
  for (const Camera& c : {oblique(), high}) {
    const glm::dmat4 viewProjection = c.projection() * c.view();
    const double pixelsPerRadian = double(c.height) / (2.0 * std::tan(0.5 * c.fovY));
    const Frustum frustum(c);
    for (const double threshold : {1.0, 4.0}) {
      SelectionOptions o;
      o.pixelThreshold = threshold;
      const auto set = selector().select(c, o);
      double worst = 0;
      std::int64_t seen = 0;
      int simplified = 0;
      for (const auto& t : set.tiles) {
        auto tile = store().read(t.key);
        ASSERT_TRUE(tile.ok()) << tile.error();
        // The coarsest mesh the renderer may draw the tile with: simplified
        // by its whole tolerance (whole tiles), else its full grid.
        std::optional<MeshSurface> adaptive;
        if (rtin::fits(tile->size, tile->validX, tile->validY)) {
          const auto errors = rtin::splitErrors(tile->raw.data(), tile->size, m.heightScale);
          adaptive.emplace(*tile, rtin::extract(errors, tile->size, t.tolerance));
          simplified += t.tolerance > 0 ? 1 : 0;
        }
        if (t.key.level == g.leafLevel() && !adaptive) {
          continue; // the leaf samples themselves
        }
        bool childInView = t.key.level == g.leafLevel();
        for (int q = 0; q < 4; ++q) {
          const TileKey child = t.key.child(q);
          childInView = childInView ||
                        (selector().table().contains(child) && frustum.intersects(selector().table().at(child).bounds));
        }
        EXPECT_TRUE(childInView) << t.key.str() << " is drawn but nothing of it is in view";
        const std::int64_t step = g.step(t.key.level), x0 = g.leafX(t.key), y0 = g.leafY(t.key);
        for (std::int64_t y = y0; y <= std::min<std::int64_t>(y0 + g.tileSize * step, g.height - 1); ++y) {
          for (std::int64_t x = x0; x <= std::min<std::int64_t>(x0 + g.tileSize * step, g.width - 1); ++x) {
            const double drawn = adaptive ? adaptive->at(double(x - x0) / double(step), double(y - y0) / double(step))
                                          : surfaceAt(*tile, g.tileSize, step, x - x0, y - y0);
            const double truth = leaf[std::size_t(y) * std::size_t(g.width) + std::size_t(x)];
            const glm::dvec3 p = metric(x, y, truth);
            const glm::dvec4 clip = viewProjection * glm::dvec4(p, 1.0);
            if (clip.w <= 0 || std::abs(clip.x) > clip.w || std::abs(clip.y) > clip.w) {
              continue; // not in view
            }
            ++seen;
            const glm::dvec3 to = p - c.position, from = metric(x, y, drawn) - c.position;
            const double pixels = std::atan2(glm::length(glm::cross(to, from)), glm::dot(to, from)) * pixelsPerRadian;
            worst = std::max(worst, pixels);
            ASSERT_LE(pixels, threshold * (1 + 1e-9)) << t.key.str() << " sample " << x << "," << y;
          }
        }
      }
      EXPECT_GT(seen, 100000) << "threshold " << threshold;
      EXPECT_GT(simplified, 10) << "threshold " << threshold << ": few tiles had slack to simplify";
      // A bound, not much looser than the truth.
      EXPECT_GT(worst, 0.2 * threshold) << "threshold " << threshold;
    }
  }
}

TEST_F(LodSelectorTest, LowerThresholdNeverSelectsFewerTriangles) {
  Camera high = oblique();
  high.position.z = 20000;
  for (const Camera& c : {oblique(), high}) {
    std::int64_t previous = 0;
    for (const double threshold : {16.0, 8.0, 4.0, 2.0, 1.0, 0.5, 0.25}) {
      SelectionOptions o;
      o.pixelThreshold = threshold;
      const auto set = selector().select(c, o);
      EXPECT_GE(set.triangles, previous) << "threshold " << threshold;
      previous = set.triangles;
    }
    EXPECT_GT(previous, 0);
  }
}

TEST_F(LodSelectorTest, QuadrantErrorsRefineNoMoreThanTheWholeTilesError) {
  // The same table with every quadrant at its tile's error (a version 1 store).
  const TileTable& table = selector().table();
  std::vector<std::vector<TileInfo>> levels(std::size_t(grid().levels));
  for (int l = 0; l < grid().levels; ++l) {
    for (int y = 0; y < grid().tilesY(l); ++y) {
      for (int x = 0; x < grid().tilesX(l); ++x) {
        TileInfo info = table.at({l, x, y});
        info.quadrantError.fill(l < grid().leafLevel() ? double(info.error) : 0.0);
        levels[std::size_t(l)].push_back(info);
      }
    }
  }
  const LodSelector whole(TileTable(grid(), std::move(levels)));
  Camera high = oblique();
  high.position.z = 20000;
  std::int64_t saved = 0;
  for (const Camera& c : {oblique(), high}) {
    for (const double threshold : {0.5, 1.0, 2.0}) {
      SelectionOptions o;
      o.pixelThreshold = threshold;
      const auto quadrants = selector().select(c, o), tiles = whole.select(c, o);
      EXPECT_LE(quadrants.triangles, tiles.triangles) << "threshold " << threshold;
      saved += tiles.triangles - quadrants.triangles;
      for (const auto& t : tiles.tiles) {
        EXPECT_LE(selector().screenError(c, t.key), whole.screenError(c, t.key) + 1e-9) << t.key.str();
      }
    }
  }
  EXPECT_GT(saved, 0);
}

TEST_F(LodSelectorTest, TriangleBudgetCapsTheSelection) {
  SelectionOptions unlimited;
  unlimited.pixelThreshold = 0.25;
  const auto full = selector().select(oblique(), unlimited);
  SelectionOptions capped = unlimited;
  capped.triangleBudget = full.triangles / 3;
  const auto set = selector().select(oblique(), capped);
  EXPECT_TRUE(set.budgetLimited);
  EXPECT_LE(set.triangles, capped.triangleBudget);
  EXPECT_GT(set.triangles, capped.triangleBudget / 4) << "the budget should be used, not wasted";
  expectExactCover(set, oblique());
  // The largest errors were refined first: what is left is no worse than
  // a coarser threshold's selection of the same size would leave.
  EXPECT_GT(set.maxScreenError, unlimited.pixelThreshold);
  SelectionOptions bytes = unlimited;
  bytes.memoryBudget = full.bytes / 2;
  const auto byBytes = selector().select(oblique(), bytes);
  EXPECT_LE(byBytes.bytes, bytes.memoryBudget);
}

TEST_F(LodSelectorTest, DrawsTheResidentAncestorAndFetchesWhatIsMissing) {
  SelectionOptions o;
  o.pixelThreshold = 0.5;
  auto shallow = [](const TileKey& k) { return k.level <= 1; };
  const auto set = selector().select(oblique(), o, shallow);
  ASSERT_FALSE(set.tiles.empty());
  for (const auto& t : set.tiles) {
    EXPECT_LE(t.key.level, 1) << t.key.str();
  }
  ASSERT_FALSE(set.fetch.empty());
  for (std::size_t i = 0; i < set.fetch.size(); ++i) {
    EXPECT_EQ(set.fetch[i].key.level, 2);
    if (i > 0) {
      EXPECT_GE(set.fetch[i - 1].priority, set.fetch[i].priority);
    }
  }
  expectExactCover(set, oblique());
  // Nothing resident: nothing drawn, the root fetched.
  const auto none = selector().select(oblique(), o, [](const TileKey&) { return false; });
  EXPECT_TRUE(none.tiles.empty());
  ASSERT_EQ(none.fetch.size(), 1u);
  EXPECT_EQ(none.fetch[0].key, (TileKey{0, 0, 0}));
}
