// The colours baked per sample at upload (terrain/gl/Shading.h).
#include <terrain/gl/Shading.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

namespace terrain::gl {
namespace {

// GL_INT_2_10_10_10_REV of a normal's components in [-1, 1], as MeshBuilder packs them.
std::uint32_t pack(float x, float y, float z) {
  auto bits = [](float v) { return std::uint32_t(std::lround(v * 511.0f)) & 0x3ffu; };
  return bits(x) | bits(y) << 10 | bits(z) << 20;
}

MeshBuilder::Vertex sample(float height, std::uint32_t normal) { return {0.0f, 0.0f, height, normal, height}; }

int channel(std::uint32_t texel, int k) { return int(texel >> (8 * k) & 0xffu); }

TEST(Shading, ASampleIsItsRampColourLitByTheSunAndCarriesTheLightInAlpha) {
  const float sunLength = std::sqrt(kSun[0] * kSun[0] + kSun[1] * kSun[1] + kSun[2] * kSun[2]);
  const float up = 0.3f + 0.7f * kSun[2] / sunLength; // a level sample
  MeshBuilder::Mesh mesh;
  // Row 0: water, the ramp's foot, its top; row 1: the same heights facing
  // away from the sun (ambient light alone), and the skirt after the grid.
  for (float h : {-5.0f, 100.0f, 1100.0f}) {
    mesh.vertices.push_back(sample(h, pack(0, 0, 1)));
  }
  const float away = -1.0f / sunLength;
  for (float h : {-5.0f, 100.0f, 1100.0f}) {
    mesh.vertices.push_back(sample(h, pack(kSun[0] * away, kSun[1] * away, kSun[2] * away)));
  }
  mesh.vertices.push_back(sample(0.0f, pack(0, 0, 1))); // skirt: not a sample
  const auto texels = shadeSamples(mesh, 3, 2, 100.0f, 1100.0f);
  ASSERT_EQ(texels.size(), 6u);
  auto expect = [&](std::uint32_t texel, const Rgb& base, float light, const char* what) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(channel(texel, k), base[std::size_t(k)] * light * 255.0f, 0.51) << what << " channel " << k;
    }
    EXPECT_NEAR(channel(texel, 3), light * 255.0f, 0.51) << what << ": the light";
  };
  expect(texels[0], kWater, up, "water");
  expect(texels[1], rampColour(0.0f), up, "the lowest sample");
  expect(texels[2], rampColour(1.0f), up, "the highest sample");
  expect(texels[3], kWater, 0.3f, "water facing away");
  expect(texels[4], rampColour(0.0f), 0.3f, "the lowest sample facing away");
  expect(texels[5], rampColour(1.0f), 0.3f, "the highest sample facing away");
  EXPECT_GT(channel(texels[2], 0), channel(texels[1], 0)) << "snow is brighter than the lowlands";
}

TEST(Shading, TheRampStartsAtSeaLevelWhenTheStoreReachesBelowIt) {
  MeshBuilder::Mesh mesh;
  mesh.vertices = {sample(500.0f, pack(0, 0, 1)), sample(1000.0f, pack(0, 0, 1))};
  // A store from -400 m to 1000 m: the ramp spans 0 .. 1000 m, so 500 m is its middle.
  const auto texels = shadeSamples(mesh, 2, 1, -400.0f, 1000.0f);
  const Rgb mid = rampColour(0.5f), top = rampColour(1.0f);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(channel(texels[0], int(k)), mid[k] * float(channel(texels[0], 3)), 1.0);
    EXPECT_NEAR(channel(texels[1], int(k)), top[k] * float(channel(texels[1], 3)), 1.0);
  }
}

TEST(Shading, TheRampIsContinuousAndEndsAtSnow) {
  for (float t = 0.0f; t < 1.0f; t += 1.0f / 256) {
    const Rgb a = rampColour(t), b = rampColour(t + 1.0f / 256);
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_LT(std::abs(a[k] - b[k]), 0.02f) << "t " << t;
    }
  }
  EXPECT_GT(rampColour(1.0f)[2], 0.95f);
}

} // namespace
} // namespace terrain::gl
