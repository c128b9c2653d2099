// The image codecs on real renders of a real DEM (OSMesa): a sort-first
// strip (colour only), a sort-last partial image (a third of the rendering
// set drawn: background and depth) and the full frame with its depth. The
// lossless codecs round-trip bit-exact, the YUV codecs keep the background
// exact and the PSNR above a bound, depth is always exact.
//
// PARTERRA_CODEC_FRAMES=DIR also writes the frames there as PNG, for
// parterra-codec-bench (PARTERRA_BENCH_IMAGES).

#include <parallel/Codec.h>
#include <parallel/PixelRegion.h>

#include <datatools/Tiler.h>
#include <terrain/TileCache.h>
#include <terrain/gl/ImageFile.h>
#include <terrain/gl/OffscreenContext.h>
#include <terrain/gl/TerrainRenderer.h>

#include "CodecChecks.h"
#include "TestSupport.h"

#include <cstring>
#include <iomanip>
#include <iostream>
#include <sstream>

using namespace parterra::test;
using parallel::CodecId;
using parallel::PixelRegion;

namespace {

constexpr int kWidth = 1280, kHeight = 1024; // the thesis frame size
// Measured on these frames (the test prints it): yuv420 40.2 dB on the strip
// (the lowest), 41.5 on the full frame, 47.8 on the partial image; the bound
// leaves a margin for renderer differences.
constexpr double kMinPsnr = 38.0;

struct Frames {
  PixelRegion strip;   // sort-first: a vertical strip, colour only
  PixelRegion partial; // sort-last: some tiles drawn, with depth
  PixelRegion full;    // everything drawn, with depth (sky above the horizon)
  std::array<std::uint8_t, 4> sky{};
};

terrain::Camera camera() {
  terrain::Camera c;
  c.position = {0, -50000, 6000};
  c.target = {0, 30000, 0};
  c.width = kWidth;
  c.height = kHeight;
  c.nearPlane = 0.5;
  return c;
}

PixelRegion wholeRegion(const terrain::Image& image, bool depth) {
  PixelRegion r = parallel::cropRegion(image, {0, 0, image.width, image.height});
  if (!depth) {
    r.depth.clear();
  }
  return r;
}

// Renders the frames once per process (building the store takes seconds).
const Frames* frames() {
  static std::unique_ptr<Frames> cached;
  static bool tried = false;
  if (tried) {
    return cached.get();
  }
  tried = true;
  const auto west = dataDir() / "srtm/N49W124.tif", east = dataDir() / "srtm/N49W123.tif";
  if (!std::filesystem::exists(west) || !std::filesystem::exists(east)) {
    return nullptr;
  }
  const auto storePath =
      std::filesystem::temp_directory_path() / ("parterra-codec-render-" + std::to_string(::getpid()));
  std::filesystem::remove_all(storePath);
  auto built = datatools::buildStore({west.string(), east.string()}, storePath.string(), {}, {});
  EXPECT_TRUE(built.ok()) << built.error();
  auto store = terrain::TileStore::open(storePath.string());
  EXPECT_TRUE(store.ok()) << store.error();
  if (!built.ok() || !store.ok()) {
    return nullptr;
  }
  terrain::TileCache cache(*store, terrain::CacheOptions{});
  auto context = terrain::gl::OffscreenContext::create(kWidth, kHeight);
  EXPECT_TRUE(context.ok()) << context.error();
  auto renderer = terrain::gl::TerrainRenderer::create((*context)->gl(), *store, cache, kWidth, kHeight);
  EXPECT_TRUE(renderer.ok()) << renderer.error();
  if (!context.ok() || !renderer.ok()) {
    return nullptr;
  }
  terrain::gl::RenderOptions options;
  options.readDepth = true;
  terrain::gl::TerrainRenderer& r = **renderer;
  auto f = std::make_unique<Frames>();
  terrain::Image full;
  r.renderComplete(camera(), options, &full);
  f->full = wholeRegion(full, true);
  f->strip = parallel::cropRegion(full, {kWidth / 4, 0, kWidth / 4 + kWidth / 5, kHeight});
  f->strip.depth.clear();
  std::memcpy(f->sky.data(), full.rgba.data(), 4); // the top-left pixel is sky
  // Sort-last: every third tile of the rendering set (all resident now).
  const auto set = r.selector().select(camera(), options.selection);
  std::vector<terrain::RenderTile> some;
  for (std::size_t i = 0; i < set.tiles.size(); i += 3) {
    some.push_back(set.tiles[i]);
  }
  const terrain::ScreenRect window{0, 0, kWidth, kHeight};
  r.prepare(some, {}, options);
  r.clear(window);
  r.draw(camera(), some, window, options);
  f->partial = wholeRegion(r.readBack(window, true), true);
  if (const char* dir = std::getenv("PARTERRA_CODEC_FRAMES"); dir != nullptr && *dir != 0) {
    for (const auto& [name, region] : {std::pair{"full", &f->full}, std::pair{"partial", &f->partial}}) {
      terrain::Image png{kWidth, kHeight, region->rgba, {}};
      EXPECT_TRUE(terrain::gl::writePng(png, std::string(dir) + "/" + name + ".png").ok());
    }
  }
  std::error_code ec;
  std::filesystem::remove_all(storePath, ec);
  cached = std::move(f);
  return cached.get();
}

std::size_t backgroundPixels(const PixelRegion& r) {
  return std::size_t(std::count(r.depth.begin(), r.depth.end(), 0.0f));
}

terrain::Image asImage(const PixelRegion& r) { return {r.rect.x1 - r.rect.x0, r.rect.y1 - r.rect.y0, r.rgba, {}}; }

class CodecRenderTest : public ::testing::TestWithParam<CodecId> {};

} // namespace

TEST(CodecRenderFrames, AreRealTerrainWithSkyAndBackground) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  const Frames* f = frames();
  ASSERT_NE(f, nullptr);
  const std::size_t n = std::size_t(kWidth) * kHeight;
  // The full frame: terrain below a sky; the partial: much more background.
  EXPECT_GT(backgroundPixels(f->full), n / 20);
  EXPECT_LT(backgroundPixels(f->full), n / 2);
  EXPECT_GT(backgroundPixels(f->partial), backgroundPixels(f->full) + n / 10);
  EXPECT_LT(backgroundPixels(f->partial), n * 95 / 100);
  EXPECT_FALSE(f->strip.hasDepth());
}

TEST_P(CodecRenderTest, RoundTripsRealFrames) {
  PARTERRA_REQUIRE_DATA(west, "srtm/N49W124.tif");
  const Frames* f = frames();
  ASSERT_NE(f, nullptr);
  const parallel::Codec& codec = parallel::codecFor(GetParam());
  std::ostringstream report;
  for (const auto& [name, region] :
       {std::pair{"strip", &f->strip}, std::pair{"partial", &f->partial}, std::pair{"full", &f->full}}) {
    std::vector<std::byte> payload;
    codec.encode(*region, f->sky, payload);
    PixelRegion back;
    back.rect = region->rect;
    const auto decoded = codec.decode(payload, back, region->hasDepth());
    ASSERT_TRUE(decoded.ok()) << name << ": " << decoded.error();
    ASSERT_EQ(back.depth.size(), region->depth.size());
    ASSERT_TRUE(back.depth.empty() ||
                std::memcmp(back.depth.data(), region->depth.data(), back.depth.size() * sizeof(float)) == 0)
        << name << ": depth is always lossless";
    const double raw = double(parallel::rawBytes(*region));
    report << " " << name << " " << std::fixed << std::setprecision(2) << raw / double(payload.size()) << ":1";
    if (codec.lossless()) {
      EXPECT_EQ(back.rgba, region->rgba) << name;
      continue;
    }
    const std::size_t n = region->rgba.size() / 4;
    for (std::size_t i = 0; i < n; ++i) {
      const bool background =
          region->hasDepth() ? region->depth[i] == 0.0f : std::memcmp(&region->rgba[4 * i], f->sky.data(), 4) == 0;
      if (background) {
        ASSERT_EQ(std::memcmp(&back.rgba[4 * i], f->sky.data(), 4), 0) << name << ": background pixel " << i;
      }
    }
    // Against the original where drawn (the background decodes to the sky colour).
    PixelRegion reference = *region;
    for (std::size_t i = 0; i < reference.depth.size(); ++i) {
      if (reference.depth[i] == 0.0f) {
        std::memcpy(&reference.rgba[4 * i], f->sky.data(), 4);
      }
    }
    const terrain::ImageError error = terrain::imageError(asImage(back), asImage(reference));
    report << " (" << std::setprecision(1) << error.psnr << " dB)";
    EXPECT_GE(error.psnr, kMinPsnr) << name;
  }
  std::cout << "[ ratio    ] " << codec.name() << ":" << report.str() << "\n";
}

INSTANTIATE_TEST_SUITE_P(Codec, CodecRenderTest, ::testing::ValuesIn(allCodecs()), codecTestName);
