#include "PartialImages.h"

#include <parallel/PixelRegion.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

using parallel::parsePartialImage;
using parallel::PartialImage;
using parallel::PixelRegion;

namespace {

PartialImage sample() {
  std::mt19937_64 rng(3);
  PartialImage image;
  image.width = 12;
  image.height = 7;
  image.regions.push_back(parterra::test::filledRegion(rng, {0, 0, 12, 7}, true, 0.3, 0));
  image.regions.push_back(parterra::test::filledRegion(rng, {3, 2, 5, 6}, false, 0, 0));
  image.regions.push_back(parterra::test::filledRegion(rng, {11, 6, 12, 7}, true, 0, 4));
  image.regions.push_back({{4, 4, 4, 6}, {}, {}}); // empty
  return image;
}

bool same(const PartialImage& a, const PartialImage& b) {
  if (a.width != b.width || a.height != b.height || a.regions.size() != b.regions.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.regions.size(); ++i) {
    const auto& x = a.regions[i];
    const auto& y = b.regions[i];
    if (x.rect.x0 != y.rect.x0 || x.rect.y0 != y.rect.y0 || x.rect.x1 != y.rect.x1 || x.rect.y1 != y.rect.y1 ||
        x.rgba != y.rgba || x.depth != y.depth) {
      return false;
    }
  }
  return true;
}

} // namespace

TEST(PixelRegion, RoundTripsRegionsWithAndWithoutDepth) {
  const PartialImage image = sample();
  ASSERT_TRUE(parallel::checkPartialImage(image).ok());
  const auto bytes = parallel::toBytes(image);
  const auto parsed = parsePartialImage(bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  EXPECT_TRUE(same(*parsed, image));
  EXPECT_TRUE(parallel::checkPartialImage(*parsed).ok());
}

TEST(PixelRegion, RoundTripsAnImageWithoutRegions) {
  const PartialImage empty{5, 3, {}};
  const auto parsed = parsePartialImage(parallel::toBytes(empty));
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  EXPECT_TRUE(same(*parsed, empty));
}

TEST(PixelRegion, RefusesEveryTruncation) {
  const auto bytes = parallel::toBytes(sample());
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    EXPECT_FALSE(parsePartialImage(std::span(bytes).first(n)).ok()) << n << " of " << bytes.size();
  }
  auto longer = bytes;
  longer.push_back(std::byte{0});
  EXPECT_FALSE(parsePartialImage(longer).ok());
}

TEST(PixelRegion, SurvivesThousandsOfRandomMutations) {
  const auto original = parallel::toBytes(sample());
  std::mt19937_64 rng(17);
  int refused = 0;
  for (int i = 0; i < 5000; ++i) {
    auto bytes = original;
    const int edits = 1 + int(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % bytes.size();
      switch (rng() % 4) {
      case 0: bytes[at] ^= std::byte(1U << (rng() % 8)); break;
      case 1: bytes[at % 64 % bytes.size()] = std::byte(rng() & 0xff); break; // mostly the headers
      case 2: bytes.resize(at); break;
      default: bytes.insert(bytes.begin() + std::ptrdiff_t(at), std::byte(rng() & 0xff)); break;
      }
      if (bytes.empty()) {
        bytes.push_back(std::byte{0});
      }
    }
    const auto parsed = parsePartialImage(bytes);
    if (parsed.ok()) {
      EXPECT_TRUE(parallel::checkPartialImage(*parsed).ok()); // a parsed image always holds its invariants
    } else {
      ++refused;
    }
  }
  EXPECT_GT(refused, 2500);
}

TEST(PixelRegion, RefusesAHugeRegionCountWithoutAllocating) {
  auto bytes = parallel::toBytes(PartialImage{4, 4, {}});
  bytes[16] = std::byte{0xff};
  bytes[17] = std::byte{0xff};
  bytes[18] = std::byte{0xff};
  bytes[19] = std::byte{0xff};
  const auto parsed = parsePartialImage(bytes);
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.error().find("cannot fit"), std::string::npos) << parsed.error();
}

TEST(PixelRegion, ChecksRectsSizesAndDepthValues) {
  const auto refused = [](const PartialImage& image, const char* what) {
    const auto checked = parallel::checkPartialImage(image);
    EXPECT_FALSE(checked.ok()) << what;
  };
  refused(PartialImage{0, 4, {}}, "zero width");
  refused(PartialImage{parallel::maxImageSide + 1, 1, {}}, "too wide");
  refused(PartialImage{8192, 8193, {}}, "too many pixels");
  refused(PartialImage{4, 4, {{{2, 0, 5, 1}, std::vector<std::uint8_t>(12), {}}}}, "past the right edge");
  refused(PartialImage{4, 4, {{{-1, 0, 1, 1}, std::vector<std::uint8_t>(8), {}}}}, "left of the image");
  refused(PartialImage{4, 4, {{{2, 0, 1, 1}, {}, {}}}}, "inverted");
  refused(PartialImage{4, 4, {{{0, 0, 2, 2}, std::vector<std::uint8_t>(15), {}}}}, "short colour");
  refused(PartialImage{4, 4, {{{0, 0, 2, 2}, std::vector<std::uint8_t>(16), std::vector<float>(3)}}}, "short depth");
  refused(PartialImage{4, 4, {{{0, 0, 1, 1}, std::vector<std::uint8_t>(4), {-0.5f}}}}, "negative depth");
  refused(PartialImage{4, 4, {{{0, 0, 1, 1}, std::vector<std::uint8_t>(4), {std::nanf("")}}}}, "NaN depth");
  EXPECT_TRUE(
      parallel::checkPartialImage(PartialImage{4, 4, {{{0, 0, 4, 4}, std::vector<std::uint8_t>(64), {}}}}).ok());
}

TEST(PixelRegion, RefusesNaNDepthOnTheWire) {
  PartialImage image{2, 1, {{{0, 0, 2, 1}, std::vector<std::uint8_t>(8), {0.5f, 0.25f}}}};
  auto bytes = parallel::toBytes(image);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(bytes.data() + bytes.size() - sizeof(float), &nan, sizeof(float));
  const auto parsed = parsePartialImage(bytes);
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.error().find("NaN"), std::string::npos) << parsed.error();
}

TEST(PixelRegion, CropsARectOfAFullImage) {
  terrain::Image full;
  full.width = 4;
  full.height = 3;
  for (int i = 0; i < 12; ++i) {
    full.rgba.insert(full.rgba.end(), {std::uint8_t(i), 0, 0, 255});
    full.depth.push_back(float(i) / 12);
  }
  const PixelRegion r = parallel::cropRegion(full, {1, 1, 3, 9});
  EXPECT_EQ(r.rect.x0, 1);
  EXPECT_EQ(r.rect.y1, 3); // clipped
  ASSERT_EQ(r.rgba.size(), 16U);
  EXPECT_EQ(r.rgba[0], 5);
  EXPECT_EQ(r.rgba[4 * 3], 10);
  EXPECT_FLOAT_EQ(r.depth[1], 6.0f / 12);
  EXPECT_TRUE(parallel::checkPartialImage(PartialImage{4, 3, {r}}).ok());
  EXPECT_TRUE(parallel::cropRegion(full, {5, 0, 9, 1}).rgba.empty());
}
