#include <datatools/VoidFill.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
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

namespace {

// The definition, searched directly: each void sample's first known sample
// along each of the 8 rays within the radius, weighted 1/d^2, summed in ray
// order. One pass, committed after it.
std::vector<float> rayMeans(const std::vector<float>& raw, const std::vector<std::uint8_t>& voids, int w, int h,
                            int radius) {
  constexpr int dx[8] = {1, 1, 0, -1, -1, -1, 0, 1};
  constexpr int dy[8] = {0, 1, 1, 1, 0, -1, -1, -1};
  std::vector<float> out = raw;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (voids[std::size_t(y) * w + x] == 0) {
        continue;
      }
      double sum = 0, weights = 0;
      for (int d = 0; d < 8; ++d) {
        for (int step = 1; step <= radius; ++step) {
          const int cx = x + dx[d] * step, cy = y + dy[d] * step;
          if (cx < 0 || cy < 0 || cx >= w || cy >= h) {
            break;
          }
          if (voids[std::size_t(cy) * w + cx] == 0) {
            const double dist2 = double(step) * step * (dx[d] != 0 && dy[d] != 0 ? 2.0 : 1.0);
            sum += raw[std::size_t(cy) * w + cx] / dist2;
            weights += 1.0 / dist2;
            break;
          }
        }
      }
      out[std::size_t(y) * w + x] = weights > 0 ? static_cast<float>(sum / weights) : -32768.0f;
    }
  }
  return out;
}

} // namespace

TEST(VoidFill, OnePassEqualsTheDirectRaySearchBitForBit) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 40; ++trial) {
    const int w = 1 + int(rng() % 70), h = 1 + int(rng() % 50), radius = 1 + int(rng() % 12);
    const double voidShare = 0.2 + 0.75 * double(rng() % 100) / 100.0;
    std::vector<float> raw(std::size_t(w) * h);
    std::vector<std::uint8_t> voids(raw.size());
    for (std::size_t i = 0; i < raw.size(); ++i) {
      raw[i] = float(rng() % 4000) * 0.37f - 200.0f;
      voids[i] = double(rng() % 1000) / 1000.0 < voidShare ? 1 : 0;
    }
    // Runs of voids, so rays travel.
    for (int k = 0; k < 6; ++k) {
      const int y = int(rng() % unsigned(h)), x0 = int(rng() % unsigned(w)), len = int(rng() % unsigned(w));
      for (int x = x0; x < std::min(w, x0 + len); ++x) {
        voids[std::size_t(y) * w + x] = 1;
      }
    }
    const auto expected = rayMeans(raw, voids, w, h, radius);
    std::vector<float> got = raw;
    std::vector<std::uint8_t> marks = voids;
    fillVoids(got.data(), marks.data(), w, h, radius, false, 1);
    for (std::size_t i = 0; i < raw.size(); ++i) {
      if (marks[i] == 2) { // filled: exactly the definition
        ASSERT_EQ(got[i], expected[i]) << "trial " << trial << " sample " << i % w << "," << i / w;
      } else if (voids[i] != 0) { // left: no known sample within the radius on any ray
        ASSERT_EQ(expected[i], -32768.0f) << "trial " << trial << " sample " << i % w << "," << i / w;
      } else {
        ASSERT_EQ(got[i], raw[i]);
      }
    }
  }
}

TEST(VoidFill, OneValidSampleFillsAWideRasterInAFewPasses) {
  const int w = 1537, h = 1025;
  std::vector<float> raw(std::size_t(w) * h, -32768.0f);
  std::vector<std::uint8_t> voids(raw.size(), 1);
  raw[std::size_t(300) * w + 1000] = 1234;
  voids[std::size_t(300) * w + 1000] = 0;
  int passes = 0;
  std::uint64_t firstLeft = 0;
  const auto r = fillVoids(raw.data(), voids.data(), w, h, 16, true, 0, [&](int pass, std::uint64_t left) {
    passes = pass;
    firstLeft = pass == 1 ? left : firstLeft;
  });
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.filled, raw.size() - 1);
  EXPECT_EQ(firstLeft, raw.size() - 1);
  EXPECT_LE(passes, 4); // the radius, then every ray to its end
  for (float v : raw) {
    ASSERT_EQ(v, 1234.0f); // within the border's range: the one value
  }
}

TEST(VoidFill, AHoleWiderThanTheRadiusStaysWithinItsBorderRange) {
  const int w = 600, h = 500;
  std::vector<float> raw(std::size_t(w) * h);
  std::vector<std::uint8_t> voids(raw.size(), 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      raw[std::size_t(y) * w + x] = float(500 + 0.8 * x - 0.3 * y + 40 * std::sin(x * 0.05) * std::cos(y * 0.07));
    }
  }
  float lo = 1e9f, hi = -1e9f;
  for (int y = 49; y <= 450; ++y) {
    for (int x = 99; x <= 500; ++x) {
      const bool inside = x >= 100 && x < 500 && y >= 50 && y < 450;
      if (inside) {
        voids[std::size_t(y) * w + x] = 1;
        raw[std::size_t(y) * w + x] = -32768.0f;
      } else {
        lo = std::min(lo, raw[std::size_t(y) * w + x]);
        hi = std::max(hi, raw[std::size_t(y) * w + x]);
      }
    }
  }
  int passes = 0;
  const auto r =
      fillVoids(raw.data(), voids.data(), w, h, 8, false, 0, [&](int pass, std::uint64_t) { passes = pass; });
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.filled, 400u * 400u);
  EXPECT_LE(passes, 4);
  for (std::size_t i = 0; i < raw.size(); ++i) {
    if (voids[i] == 2) {
      ASSERT_GE(raw[i], lo) << i % w << "," << i / w;
      ASSERT_LE(raw[i], hi) << i % w << "," << i / w;
    }
  }
}
