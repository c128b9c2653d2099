// The image codecs (Codec.h): every lossless codec round-trips bit-exact on
// adversarial regions, the YUV codecs keep the background exact and do not
// smear chroma across silhouettes, and every decoder survives damaged input.

#include <parallel/Codec.h>
#include <parallel/PixelRegion.h>

#include <gtest/gtest.h>

#include "CodecChecks.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <utility>
#include <vector>

using namespace parterra::test;
using parallel::Codec;
using parallel::CodecId;
using parallel::PixelRegion;

namespace {

constexpr std::array<std::uint8_t, 4> kBackground{12, 34, 56, 255};

enum class Kind {
  background, // every pixel background (depth 0, colour the background colour)
  noise,      // random bytes, random depth
  onePixel,   // background but one drawn pixel
  rowRuns,    // runs of 37 equal pixels, straddling row ends; depth in steps
  markers,    // bytes that look like run headers: 0x80, 0xff, 0x01, pairs that almost repeat
  smooth,     // gradients like terrain colour, smooth depth with sky patches
};

const char* kindName(Kind k) {
  switch (k) {
  case Kind::background: return "background";
  case Kind::noise: return "noise";
  case Kind::onePixel: return "onePixel";
  case Kind::rowRuns: return "rowRuns";
  case Kind::markers: return "markers";
  case Kind::smooth: return "smooth";
  }
  return "?";
}

PixelRegion makeRegion(Kind kind, int w, int h, bool withDepth, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  PixelRegion r;
  r.rect = {3, 5, 3 + w, 5 + h};
  const std::size_t n = std::size_t(w) * std::size_t(h);
  r.rgba.resize(n * 4);
  if (withDepth) {
    r.depth.resize(n);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t x = i % std::size_t(std::max(w, 1));
    const std::size_t y = i / std::size_t(std::max(w, 1));
    std::uint8_t* p = &r.rgba[4 * i];
    float d = 0.0f;
    switch (kind) {
    case Kind::background: std::memcpy(p, kBackground.data(), 4); break;
    case Kind::noise:
      for (int c = 0; c < 4; ++c) {
        p[c] = std::uint8_t(rng());
      }
      d = (rng() % 4 == 0) ? 0.0f : float(rng() % 1000000) / 1e6f;
      break;
    case Kind::onePixel:
      std::memcpy(p, kBackground.data(), 4);
      if (i == n / 2) {
        p[0] = 200;
        p[1] = 10;
        p[2] = 90;
        d = 0.75f;
      }
      break;
    case Kind::rowRuns: {
      const std::size_t run = i / 37;
      p[0] = std::uint8_t(run * 17);
      p[1] = std::uint8_t(run * 5);
      p[2] = 0x80;
      p[3] = 255;
      d = run % 3 == 0 ? 0.0f : float(run % 7) / 8.0f;
      break;
    }
    case Kind::markers: {
      static constexpr std::uint8_t values[] = {0x80, 0xff, 0x01, 0x00, 0x7f, 0x81};
      const std::uint8_t v = values[(i / 2) % 6];
      p[0] = v;
      p[1] = v;
      p[2] = std::uint8_t(i % 3 == 2 ? v ^ 1 : v);
      p[3] = 0xff;
      const std::uint32_t bits = 0x3f800000U ^ std::uint32_t(i % 5 == 0 ? 0x80 : 0x01);
      d = std::bit_cast<float>(bits & 0x7fffffffU);
      break;
    }
    case Kind::smooth:
      p[0] = std::uint8_t(60 + (x * 3 + y) % 120);
      p[1] = std::uint8_t(90 + (x + 2 * y) / 4 % 100);
      p[2] = std::uint8_t(40 + y % 50);
      p[3] = 255;
      d = (x + y) % 23 < 4 ? 0.0f : 0.2f + 0.001f * float(x) + 0.0005f * float(y);
      break;
    }
    if (withDepth) {
      r.depth[i] = d;
    }
  }
  if (withDepth) {
    // Depth 0 is background: its colour is the background's (as a renderer leaves it).
    for (std::size_t i = 0; i < n; ++i) {
      if (r.depth[i] == 0.0f && kind != Kind::noise) {
        std::memcpy(&r.rgba[4 * i], kBackground.data(), 4);
      }
    }
  }
  return r;
}

struct Size {
  int w;
  int h;
};
constexpr Size kSizes[] = {{1, 1}, {17, 3}, {1, 1000}, {1000, 1}, {2, 2}, {3, 5}, {64, 48}, {0, 0}, {0, 7}};
constexpr Kind kKinds[] = {Kind::background, Kind::noise, Kind::onePixel, Kind::rowRuns, Kind::markers, Kind::smooth};

std::vector<std::byte> encoded(const Codec& codec, const PixelRegion& r) {
  std::vector<std::byte> out;
  codec.encode(r, kBackground, out);
  return out;
}

terrain::Result<PixelRegion> decoded(const Codec& codec, std::span<const std::byte> payload, const PixelRegion& like) {
  PixelRegion r;
  r.rect = like.rect;
  if (auto ok = codec.decode(payload, r, like.hasDepth()); !ok) {
    return terrain::fail(ok.error());
  }
  return r;
}

bool sameBits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
}

bool isBackground(const PixelRegion& r, std::size_t i) {
  return r.hasDepth() ? r.depth[i] == 0.0f : std::memcmp(&r.rgba[4 * i], kBackground.data(), 4) == 0;
}

class CodecTest : public ::testing::TestWithParam<CodecId> {
protected:
  const Codec& codec() const { return parallel::codecFor(GetParam()); }
};

} // namespace

TEST(CodecRegistry, NamesEveryCodecInWireOrderAndRefusesUnknownNames) {
  const auto names = parallel::codecNames();
  ASSERT_EQ(names.size(), std::size_t(parallel::codecCount));
  const std::vector<std::string_view> expected{"none",   "rle64",      "rle-component", "rle-swizzle",
                                               "yuv420", "yuv420-rle", "lz4",           "zstd"};
  EXPECT_EQ(names, expected);
  for (int i = 0; i < parallel::codecCount; ++i) {
    const auto id = parallel::codecByName(names[std::size_t(i)]);
    ASSERT_TRUE(id.ok()) << id.error();
    EXPECT_EQ(int(*id), i);
    EXPECT_EQ(int(parallel::codecFor(*id).id()), i);
  }
  const auto unknown = parallel::codecByName("rle");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("none, rle64, rle-component, rle-swizzle, yuv420, yuv420-rle, lz4, zstd"),
            std::string::npos)
      << unknown.error();
  EXPECT_FALSE(parallel::codecFor(CodecId::yuv420).lossless());
  EXPECT_FALSE(parallel::codecFor(CodecId::yuv420Rle).lossless());
  EXPECT_TRUE(parallel::codecFor(CodecId::rleSwizzle).lossless());
}

TEST_P(CodecTest, RoundTripsAdversarialRegions) {
  std::uint64_t seed = 1;
  for (const Kind kind : kKinds) {
    for (const Size size : kSizes) {
      for (const bool withDepth : {false, true}) {
        if (withDepth && size.w * size.h == 0) {
          continue; // an empty region has no depth
        }
        const PixelRegion original = makeRegion(kind, size.w, size.h, withDepth, seed++);
        const auto payload = encoded(codec(), original);
        const auto back = decoded(codec(), payload, original);
        const std::string what = std::string(kindName(kind)) + " " + std::to_string(size.w) + "x" +
                                 std::to_string(size.h) + (withDepth ? " with depth" : " colour only");
        ASSERT_TRUE(back.ok()) << what << ": " << back.error();
        ASSERT_EQ(back->rgba.size(), original.rgba.size()) << what;
        ASSERT_TRUE(sameBits(back->depth, original.depth)) << what << ": depth is always lossless";
        if (codec().lossless()) {
          EXPECT_EQ(back->rgba, original.rgba) << what;
        } else {
          for (std::size_t i = 0; i < original.rgba.size() / 4; ++i) {
            if (isBackground(original, i)) {
              ASSERT_EQ(std::memcmp(&back->rgba[4 * i], kBackground.data(), 4), 0) << what << ": pixel " << i;
            } else {
              ASSERT_EQ(back->rgba[4 * i + 3], original.rgba[4 * i + 3]) << what << ": alpha of pixel " << i;
            }
          }
        }
        if (size.w * size.h == 0) {
          EXPECT_TRUE(payload.empty()) << what;
        }
      }
    }
  }
}

TEST_P(CodecTest, CompressesBackgroundToAlmostNothing) {
  const PixelRegion region = makeRegion(Kind::background, 640, 512, true, 7);
  const std::size_t bytes = encoded(codec(), region).size();
  switch (GetParam()) {
  case CodecId::none: EXPECT_EQ(bytes, 8 * region.depth.size()); break;
  case CodecId::yuv420: EXPECT_LT(bytes, region.rgba.size() * 2 / 5); break; // raw planes: a fixed 1.5 bytes a pixel
  default: EXPECT_LT(bytes, region.rgba.size() / 100); break;
  }
}

TEST_P(CodecTest, KeepsANonConstantAlphaExactly) {
  PixelRegion region = makeRegion(Kind::smooth, 33, 9, false, 5);
  for (std::size_t i = 0; i < region.rgba.size() / 4; ++i) {
    region.rgba[4 * i + 3] = std::uint8_t(i % 7 == 0 ? 128 : 255);
  }
  const auto back = decoded(codec(), encoded(codec(), region), region);
  ASSERT_TRUE(back.ok()) << back.error();
  for (std::size_t i = 0; i < region.rgba.size() / 4; ++i) {
    if (!isBackground(region, i)) {
      ASSERT_EQ(back->rgba[4 * i + 3], region.rgba[4 * i + 3]) << i;
    }
  }
}

TEST_P(CodecTest, RefusesEveryTruncation) {
  for (const Kind kind : {Kind::noise, Kind::smooth, Kind::onePixel}) {
    for (const bool withDepth : {false, true}) {
      const PixelRegion original = makeRegion(kind, 7, 5, withDepth, 11);
      const auto payload = encoded(codec(), original);
      for (std::size_t n = 0; n < payload.size(); ++n) {
        const auto back = decoded(codec(), std::span(payload).first(n), original);
        EXPECT_FALSE(back.ok()) << kindName(kind) << ": prefix of " << n << " of " << payload.size();
        if (!back.ok()) {
          EXPECT_EQ(back.error().rfind(std::string(codec().name()) + ": ", 0), 0U) << back.error();
        }
      }
      auto longer = payload;
      longer.push_back(std::byte{0});
      EXPECT_FALSE(decoded(codec(), longer, original).ok()) << kindName(kind) << ": a byte too many";
    }
  }
}

TEST_P(CodecTest, SurvivesRandomMutationsWithAnErrorOrAFullDecode) {
  std::mt19937_64 rng(23 + std::uint64_t(GetParam()));
  int refused = 0;
  int trials = 0;
  for (const Kind kind : {Kind::noise, Kind::smooth, Kind::background, Kind::rowRuns}) {
    for (const bool withDepth : {false, true}) {
      const PixelRegion original = makeRegion(kind, 9, 6, withDepth, rng());
      const auto payload = encoded(codec(), original);
      for (int t = 0; t < 1500; ++t, ++trials) {
        auto bytes = payload;
        const int edits = 1 + int(rng() % 3);
        for (int e = 0; e < edits && !bytes.empty(); ++e) {
          const std::size_t at = rng() % bytes.size();
          switch (rng() % 5) {
          case 0: bytes[at] ^= std::byte(1U << (rng() % 8)); break;
          case 1: bytes[at] = std::byte(rng() & 0xff); break;
          case 2: bytes.resize(at); break;
          case 3: bytes.insert(bytes.begin() + std::ptrdiff_t(at), std::byte(rng() & 0xff)); break;
          default: bytes[at] = std::byte{0xff}; break;
          }
        }
        PixelRegion r;
        r.rect = original.rect;
        if (codec().decode(bytes, r, withDepth).ok()) {
          ASSERT_EQ(r.rgba.size(), original.rgba.size());
          ASSERT_EQ(r.depth.size(), original.depth.size());
        } else {
          ++refused;
        }
      }
    }
  }
  if (GetParam() != CodecId::none) { // raw takes any bytes of the right size
    EXPECT_GT(refused, trials / 4);
  }
}

TEST_P(CodecTest, RoundTripsThroughThePartialImageWireFormat) {
  parallel::PartialImage image;
  image.width = 80;
  image.height = 60;
  image.regions.push_back(makeRegion(Kind::smooth, 40, 30, true, 1));
  image.regions.push_back(makeRegion(Kind::noise, 17, 3, false, 2));
  image.regions.push_back(makeRegion(Kind::onePixel, 1, 1, true, 3));
  image.regions.push_back({{4, 4, 4, 6}, {}, {}}); // empty
  ASSERT_TRUE(parallel::checkPartialImage(image).ok());
  const auto bytes = parallel::toBytes(image, {GetParam(), kBackground});
  const auto parsed = parallel::parsePartialImage(bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  ASSERT_EQ(parsed->regions.size(), image.regions.size());
  for (std::size_t i = 0; i < image.regions.size(); ++i) {
    const auto& a = image.regions[i];
    const auto& b = parsed->regions[i];
    EXPECT_EQ(a.rect.x0, b.rect.x0);
    EXPECT_EQ(a.rect.y1, b.rect.y1);
    EXPECT_TRUE(sameBits(a.depth, b.depth)) << i;
    if (codec().lossless()) {
      EXPECT_EQ(a.rgba, b.rgba) << i;
    } else {
      EXPECT_EQ(a.rgba.size(), b.rgba.size()) << i;
    }
  }
  // The codec byte is this codec's wire value.
  EXPECT_EQ(int(bytes[20 + 17]), int(GetParam()));
  // Damage through the parser: errors, never crashes.
  std::mt19937_64 rng(99);
  for (int t = 0; t < 2000; ++t) {
    auto damaged = bytes;
    const std::size_t at = rng() % damaged.size();
    damaged[at] ^= std::byte(1U << (rng() % 8));
    if (rng() % 4 == 0) {
      damaged.resize(rng() % damaged.size());
    }
    const auto again = parallel::parsePartialImage(damaged);
    if (again.ok()) {
      EXPECT_TRUE(parallel::checkPartialImage(*again).ok());
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Codec, CodecTest, ::testing::ValuesIn(allCodecs()), codecTestName);

TEST(CodecWire, RefusesAnUnknownCodecByte) {
  parallel::PartialImage image{4, 4, {makeRegion(Kind::smooth, 2, 2, true, 1)}};
  image.regions[0].rect = {0, 0, 2, 2};
  auto bytes = parallel::toBytes(image);
  bytes[20 + 17] = std::byte{parallel::codecCount};
  const auto parsed = parallel::parsePartialImage(bytes);
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.error().find("unknown codec 8"), std::string::npos) << parsed.error();
}

TEST(CodecWire, DefaultEncodingIsRaw) {
  parallel::PartialImage image{4, 4, {makeRegion(Kind::noise, 2, 2, true, 1)}};
  image.regions[0].rect = {0, 0, 2, 2};
  const auto bytes = parallel::toBytes(image);
  EXPECT_EQ(int(bytes[20 + 17]), 0);
  EXPECT_EQ(bytes.size(), std::size_t(20 + 28 + 4 * 8));
}

TEST(CodecWire, EncodesFixedRegionsToTheBytesOfTheFormat) {
  // The wire format of the codecs whose bytes are ours: a change of these
  // hashes is a change of the format (lz4 and zstd bytes are the library's).
  const auto fnv1a = [](const std::vector<std::byte>& bytes, std::uint64_t h) {
    for (const std::byte b : bytes) {
      h = (h ^ std::uint64_t(b)) * 0x100000001b3ULL;
    }
    return h;
  };
  const PixelRegion regions[] = {makeRegion(Kind::smooth, 17, 3, true, 1), makeRegion(Kind::markers, 64, 48, false, 2),
                                 makeRegion(Kind::noise, 3, 5, true, 3), makeRegion(Kind::rowRuns, 1000, 1, true, 4),
                                 makeRegion(Kind::onePixel, 5, 3, false, 5)};
  const std::pair<CodecId, std::uint64_t> expected[] = {
      {CodecId::none, 0x3b6b9ff1e2aca9c9ULL},         {CodecId::rle64, 0x67d6e423afe49731ULL},
      {CodecId::rleComponent, 0x68b6060642068904ULL}, {CodecId::rleSwizzle, 0x0e1089390cbe5c2dULL},
      {CodecId::yuv420, 0x8870fd6f95dd72a8ULL},       {CodecId::yuv420Rle, 0xdb4777430b44d64dULL}};
  for (const auto& [id, hash] : expected) {
    std::uint64_t h = 0xcbf29ce484222325ULL;
    for (const PixelRegion& r : regions) {
      h = fnv1a(encoded(parallel::codecFor(id), r), h);
    }
    EXPECT_EQ(h, hash) << parallel::codecFor(id).name() << ": 0x" << std::hex << h;
  }
}

TEST(CodecWire, RefusesDecodedNegativeDepth) {
  // A region whose depth code decodes to -0.5: the parser's depth check runs after decoding.
  parallel::PartialImage image{4, 4, {makeRegion(Kind::smooth, 2, 1, true, 1)}};
  image.regions[0].rect = {0, 0, 2, 1};
  image.regions[0].depth = {0.5f, 0.5f};
  auto bytes = parallel::toBytes(image, {CodecId::zstd, kBackground});
  // Re-encode with a negative value through the codec, bypassing checkPartialImage.
  PixelRegion bad = image.regions[0];
  bad.depth = {0.5f, -0.5f};
  std::vector<std::byte> payload;
  parallel::codecFor(CodecId::rleSwizzle).encode(bad, kBackground, payload);
  std::vector<std::byte> wire(bytes.begin(), bytes.begin() + 20 + 28);
  wire[20 + 17] = std::byte{std::uint8_t(CodecId::rleSwizzle)};
  const auto size = std::uint64_t(payload.size());
  std::memcpy(wire.data() + 20 + 20, &size, 8);
  wire.insert(wire.end(), payload.begin(), payload.end());
  const auto parsed = parallel::parsePartialImage(wire);
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.error().find("negative or NaN"), std::string::npos) << parsed.error();
}

TEST(CodecYuv, DoesNotSmearChromaAcrossASilhouette) {
  // 2x2 blocks, each half background (depth 0, blue-grey sky) and half red terrain.
  for (const CodecId id : {CodecId::yuv420, CodecId::yuv420Rle}) {
    for (const bool withDepth : {true, false}) {
      PixelRegion r;
      r.rect = {0, 0, 7, 5};
      const std::size_t n = 35;
      r.rgba.resize(n * 4);
      if (withDepth) {
        r.depth.resize(n);
      }
      const std::array<std::uint8_t, 4> sky{110, 150, 230, 255};
      for (std::size_t i = 0; i < n; ++i) {
        const bool terrain = (i % 7) % 2 == 0; // even columns red
        const std::array<std::uint8_t, 4> red{220, 20, 30, 255};
        std::memcpy(&r.rgba[4 * i], terrain ? red.data() : sky.data(), 4);
        if (withDepth) {
          r.depth[i] = terrain ? 0.5f : 0.0f;
        }
      }
      std::vector<std::byte> payload;
      parallel::codecFor(id).encode(r, sky, payload);
      PixelRegion back;
      back.rect = r.rect;
      ASSERT_TRUE(parallel::codecFor(id).decode(payload, back, withDepth).ok());
      for (std::size_t i = 0; i < n; ++i) {
        const bool terrain = (i % 7) % 2 == 0;
        if (terrain) {
          EXPECT_NEAR(back.rgba[4 * i], 220, 6) << i;
          EXPECT_NEAR(back.rgba[4 * i + 1], 20, 6) << i;
          EXPECT_NEAR(back.rgba[4 * i + 2], 30, 6) << i;
        } else {
          EXPECT_EQ(std::memcmp(&back.rgba[4 * i], sky.data(), 4), 0) << i;
        }
      }
    }
  }
}

TEST(CodecYuv, HalvesTheColourOfADrawnRegion) {
  const PixelRegion r = makeRegion(Kind::smooth, 64, 48, false, 3);
  std::vector<std::byte> payload;
  parallel::codecFor(CodecId::yuv420).encode(r, kBackground, payload);
  EXPECT_LE(payload.size(), r.rgba.size() / 2 + 64);
}
