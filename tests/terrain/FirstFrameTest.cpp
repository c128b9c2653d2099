// No empty first frames (OSMesa): with the coarse levels primed, frame 1 of
// every built-in path on every test DEM draws terrain wherever the complete
// frame of the same camera has it, without waiting for the disk.

#include <datatools/Tiler.h>
#include <terrain/CameraPath.h>
#include <terrain/TileCache.h>
#include <terrain/gl/OffscreenContext.h>
#include <terrain/gl/TerrainRenderer.h>

#include "TestSupport.h"

#include <unistd.h>

using namespace parterra::test;
using namespace terrain;

namespace {

constexpr int kWidth = 320, kHeight = 256;

struct Dem {
  const char* name;
  std::vector<const char*> files; // under the data folder
  double spacing = 0;             // unreferenced rasters
  double heightScale = 0;
};

const std::vector<Dem>& dems() {
  static const std::vector<Dem> all = {
      {"n49", {"srtm/N49W124.tif", "srtm/N49W123.tif"}},
      {"puget", {"puget_sound/ps_height_1k.png"}, 160, 0.1},
      {"everest", {"srtm/N27E086.hgt"}},
      {"alps", {"srtm/N46E008.tif"}},
      {"kattegat", {"srtm/N57E011.hgt"}},
      {"canberra", {"srtm/S36E149.tif"}},
  };
  return all;
}

class FirstFrameTest : public ::testing::TestWithParam<Dem> {
protected:
  void SetUp() override {
    for (const char* f : GetParam().files) {
      if (!std::filesystem::exists(dataDir() / f)) {
        if (inCi()) {
          FAIL() << "real test data missing in CI (set PARTERRA_DATA): " << f;
        }
        GTEST_SKIP() << "real test data missing: " << f;
      }
    }
    store_ = std::filesystem::temp_directory_path() /
             ("parterra-first-" + std::string(GetParam().name) + "-" + std::to_string(::getpid()));
    std::vector<std::string> inputs;
    for (const char* f : GetParam().files) {
      inputs.push_back((dataDir() / f).string());
    }
    datatools::TilerOptions options;
    // The tiler's budget counts the whole process, which has rendered
    // before when the suite runs in one process (sanitizer builds).
    options.memoryBytes = 4ull << 30;
    options.source.spacing = GetParam().spacing;
    if (GetParam().heightScale != 0) {
      options.source.heightScale = GetParam().heightScale;
    }
    auto built = datatools::buildStore(inputs, store_.string(), options, {});
    ASSERT_TRUE(built.ok()) << built.error();
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(store_, ec);
  }
  std::filesystem::path store_;
};

TEST_P(FirstFrameTest, FrameOneOfEveryPathShowsTheWholeTerrainWithoutWaiting) {
  auto store = TileStore::open(store_.string());
  ASSERT_TRUE(store.ok()) << store.error();
  for (const char* pathName : {"turn", "zoom", "flyover"}) {
    SCOPED_TRACE(pathName);
    TileCache cache(*store, CacheOptions{});
    auto context = gl::OffscreenContext::create(kWidth, kHeight);
    ASSERT_TRUE(context.ok()) << context.error();
    auto renderer = gl::TerrainRenderer::create((*context)->gl(), *store, cache, kWidth, kHeight);
    ASSERT_TRUE(renderer.ok()) << renderer.error();
    gl::RenderOptions o;
    o.readDepth = true;
    const auto primed = (*renderer)->prime(8ull << 20, o);
    EXPECT_GE(primed.levels, 2) << "8 MiB holds more than the root";
    EXPECT_EQ(primed.failed, 0u);
    EXPECT_LE(primed.bytes, 8ull << 20);

    const auto path = CameraPath::builtin(pathName, store->manifest());
    ASSERT_TRUE(path.ok()) << path.error();
    const Camera first = path->at(0.0, kWidth, kHeight);
    gl::Image frame1, complete;
    const auto s = (*renderer)->render(first, o, &frame1);
    EXPECT_EQ(s.fetchWaitMs, 0.0);
    EXPECT_EQ(s.missing, 0) << "a visible tile with nothing resident to stand in for it";
    EXPECT_GT(s.triangles, 0);
    (*renderer)->renderComplete(first, o, &complete);
    std::size_t terrain = 0, uncovered = 0;
    for (std::size_t i = 0; i < complete.depth.size(); ++i) {
      if (complete.depth[i] > 0) {
        ++terrain;
        uncovered += frame1.depth[i] > 0 ? 0 : 1;
      }
    }
    ASSERT_GT(terrain, 0u);
    // The coarse levels are the fine ones decimated: their ridgelines may sit
    // a little lower against the sky, and nowhere else may they leave sky.
    const double share = double(uncovered) / double(terrain);
    EXPECT_LE(share, 0.002) << uncovered << " of " << terrain << " terrain pixels are sky in frame 1";
    std::printf("%s %s: frame 1 covers %.4f %% of the terrain; primed levels 0-%d, %d tiles, %.2f MiB, %.0f ms\n",
                GetParam().name, pathName, 100.0 * (1.0 - share), primed.levels - 1, primed.tiles,
                double(primed.bytes) / 1048576.0, primed.ms);
  }
}

INSTANTIATE_TEST_SUITE_P(TestDems, FirstFrameTest, ::testing::ValuesIn(dems()),
                         [](const auto& p) { return std::string(p.param.name); });

} // namespace
