#include <datatools/VoidFill.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

using datatools::fillVoids;

TEST(VoidFill, FillsAHoleWithValuesWithinTheRangeOfItsBorder) {
  const int w = 40, h = 30;
  std::vector<float> raw(w * h);
  std::vector<std::uint8_t> voids(w * h, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      raw[y * w + x] = static_cast<float>(100 + 3 * x + 2 * y);
    }
  }
  float lo = 1e9f, hi = -1e9f;
  for (int y = 10; y < 20; ++y) {
    for (int x = 12; x < 25; ++x) {
      voids[y * w + x] = 1;
      raw[y * w + x] = -32768;
    }
  }
  for (int y = 9; y <= 20; ++y) {
    for (int x = 11; x <= 25; ++x) {
      if (voids[y * w + x] == 0) {
        lo = std::min(lo, raw[y * w + x]);
        hi = std::max(hi, raw[y * w + x]);
      }
    }
  }
  const auto r = fillVoids(raw.data(), voids.data(), w, h, 64, true);
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.filled, 10u * 13u);
  for (int i = 0; i < w * h; ++i) {
    if (voids[i] != 0) {
      EXPECT_GE(raw[i], lo);
      EXPECT_LE(raw[i], hi);
      EXPECT_EQ(raw[i], std::round(raw[i]));
    }
  }
  // A plane stays close to a plane.
  EXPECT_NEAR(raw[15 * w + 18], 100 + 3 * 18 + 2 * 15, 6.0);
}

TEST(VoidFill, ClosesVoidsWiderThanTheRadiusInSeveralPasses) {
  const int w = 64, h = 8;
  std::vector<float> raw(w * h, 0.0f);
  std::vector<std::uint8_t> voids(w * h, 1);
  for (int y = 0; y < h; ++y) {
    raw[y * w] = 10;
    voids[y * w] = 0;
  }
  const auto r = fillVoids(raw.data(), voids.data(), w, h, 4, false);
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.filled, std::uint64_t(w * h - h));
  for (float v : raw) {
    EXPECT_FLOAT_EQ(v, 10.0f);
  }
}

TEST(VoidFill, ReportsAWindowWithoutAnyValidSample) {
  std::vector<float> raw(16, -32768.0f);
  std::vector<std::uint8_t> voids(16, 1);
  const auto r = fillVoids(raw.data(), voids.data(), 4, 4, 8, true);
  EXPECT_FALSE(r.complete);
  EXPECT_EQ(r.filled, 0u);
}

TEST(VoidFill, LeavesValidSamplesUntouched) {
  std::vector<float> raw = {1, 2, 3, 4, 5, 6, 7, 8, 9};
  std::vector<std::uint8_t> voids = {0, 0, 0, 0, 1, 0, 0, 0, 0};
  const auto before = raw;
  fillVoids(raw.data(), voids.data(), 3, 3, 2, false);
  for (int i = 0; i < 9; ++i) {
    if (i != 4) {
      EXPECT_EQ(raw[i], before[i]);
    }
  }
  EXPECT_FLOAT_EQ(raw[4], 5.0f); // symmetric neighbours
}
