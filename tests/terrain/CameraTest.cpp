#include <terrain/Camera.h>

#include <gtest/gtest.h>

#include <random>

using terrain::Box;
using terrain::Camera;
using terrain::Frustum;
using terrain::ScreenRect;

namespace {

Camera testCamera() {
  Camera c;
  c.position = {100, -2000, 800};
  c.target = {300, 5000, 0};
  c.width = 640;
  c.height = 480;
  return c;
}

// Pixel coordinates (x right, y down from the top row) of p under `projection`
// for a viewport of w x h.
glm::dvec2 pixelOf(const glm::dmat4& projection, const Camera& c, const glm::dvec3& p, int w, int h) {
  const glm::dvec4 clip = projection * c.view() * glm::dvec4(p, 1.0);
  return {(clip.x / clip.w * 0.5 + 0.5) * w, (0.5 - clip.y / clip.w * 0.5) * h};
}

} // namespace

TEST(CameraTest, OffAxisWindowProjectionSeesTheFullViewsPixels) {
  const Camera c = testCamera();
  const ScreenRect window{213, 40, 427, 300};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> x(-3000, 3000), y(0, 9000), z(0, 600);
  for (int i = 0; i < 200; ++i) {
    const glm::dvec3 p(x(rng), y(rng), z(rng));
    const glm::dvec2 full = pixelOf(c.projection(), c, p, c.width, c.height);
    const glm::dvec2 sub = pixelOf(c.projection(window), c, p, window.x1 - window.x0, window.y1 - window.y0);
    EXPECT_NEAR(sub.x, full.x - window.x0, 1e-6);
    EXPECT_NEAR(sub.y, full.y - window.y0, 1e-6);
  }
}

TEST(CameraTest, WindowFrustumKeepsExactlyWhatProjectsIntoTheWindow) {
  const Camera c = testCamera();
  const ScreenRect window{160, 0, 320, 480}; // a vertical strip
  const Frustum strip(c, window), full(c);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> x(-6000, 6000), y(-1000, 12000), z(-200, 900);
  int inside = 0, outside = 0;
  for (int i = 0; i < 2000; ++i) {
    const glm::dvec3 p(x(rng), y(rng), z(rng));
    const Box tiny{p - glm::dvec3(1e-3), p + glm::dvec3(1e-3)};
    if (!full.intersects(tiny)) {
      EXPECT_FALSE(strip.intersects(tiny));
      continue;
    }
    const glm::dvec2 px = pixelOf(c.projection(), c, p, c.width, c.height);
    const bool in = px.x > window.x0 + 0.01 && px.x < window.x1 - 0.01;
    const bool out = px.x < window.x0 - 0.01 || px.x > window.x1 + 0.01;
    if (in) {
      EXPECT_TRUE(strip.intersects(tiny)) << px.x;
      ++inside;
    } else if (out) {
      EXPECT_FALSE(strip.intersects(tiny)) << px.x;
      ++outside;
    }
  }
  EXPECT_GT(inside, 50);
  EXPECT_GT(outside, 50);
}

TEST(CameraTest, FullWindowFrustumIsTheCamerasFrustum) {
  const Camera c = testCamera();
  const Frustum a(c), b(c, ScreenRect{0, 0, c.width, c.height});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> x(-8000, 8000), y(-3000, 12000), z(-500, 2000), s(1, 800);
  for (int i = 0; i < 1000; ++i) {
    const glm::dvec3 p(x(rng), y(rng), z(rng));
    const Box box{p, p + glm::dvec3(s(rng), s(rng), s(rng))};
    EXPECT_EQ(a.intersects(box), b.intersects(box));
  }
}

TEST(CameraTest, RectanglesIntersectToTheirOverlapOrToAnEmptyOne) {
  const auto same = [](ScreenRect a, ScreenRect b) {
    return a.x0 == b.x0 && a.y0 == b.y0 && a.x1 == b.x1 && a.y1 == b.y1;
  };
  EXPECT_TRUE(same(terrain::intersect({-5, 10, 700, 30}, {0, 0, 640, 480}), {0, 10, 640, 30}));
  EXPECT_TRUE(same(terrain::intersect({0, 0, 640, 480}, {0, 0, 640, 480}), {0, 0, 640, 480}));
  const ScreenRect none = terrain::intersect({700, 10, 800, 30}, {0, 0, 640, 480});
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(none.area(), 0);
  EXPECT_TRUE(terrain::intersect({0, 0, 10, 10}, {10, 0, 20, 10}).empty()); // touching edges share no pixel
}
