#include <terrain/Camera.h>

#include <gtest/gtest.h>

#include <cmath>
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

namespace {

// The pixels of c's viewport whose centre's ray meets `box` at or beyond
// the near plane: what the box covers on screen, counted.
long long coveredPixels(const Camera& c, const Box& box, ScreenRect* bounds) {
  const glm::dvec3 f = c.forward(), r = c.right(), u = c.trueUp();
  const double tanY = std::tan(0.5 * c.fovY), tanX = tanY * c.width / c.height;
  long long covered = 0;
  *bounds = ScreenRect{c.width, c.height, 0, 0};
  for (int py = 0; py < c.height; ++py) {
    for (int px = 0; px < c.width; ++px) {
      const double x = 2.0 * (px + 0.5) / c.width - 1.0, y = 1.0 - 2.0 * (py + 0.5) / c.height;
      const glm::dvec3 d = f + r * (x * tanX) + u * (y * tanY); // view depth t at c.position + t d
      double lo = c.nearPlane, hi = 1e300;
      for (int a = 0; a < 3; ++a) {
        if (std::abs(d[a]) < 1e-15) {
          if (c.position[a] < box.lo[a] || c.position[a] > box.hi[a]) {
            hi = -1;
          }
          continue;
        }
        const double t0 = (box.lo[a] - c.position[a]) / d[a], t1 = (box.hi[a] - c.position[a]) / d[a];
        lo = std::max(lo, std::min(t0, t1));
        hi = std::min(hi, std::max(t0, t1));
      }
      if (lo <= hi) {
        ++covered;
        *bounds = ScreenRect{std::min(bounds->x0, px), std::min(bounds->y0, py), std::max(bounds->x1, px + 1),
                             std::max(bounds->y1, py + 1)};
      }
    }
  }
  return covered;
}

} // namespace

TEST(CameraTest, AFootprintIsWhatTheBoxCoversInFrontOfTheNearPlane) {
  Camera c;
  c.position = {0, 0, 30};
  c.target = {0, 400, 0};
  c.width = 320;
  c.height = 256;
  const Frustum frustum(c);
  // A flat tile ahead; one under the camera reaching behind it (it crosses
  // the near plane, where a rectangle of its corners has no meaning); a
  // tall box beside the view; one behind the camera.
  const Box ahead{{-40, 150, 0}, {60, 260, 0}}, under{{-50, -80, 0}, {50, 60, 4}}, tall{{35, 40, -5}, {70, 90, 80}},
      behind{{-50, -300, 0}, {50, -100, 10}};
  for (const Box& box : {ahead, under, tall}) {
    ScreenRect counted;
    const long long covered = coveredPixels(c, box, &counted);
    ASSERT_GT(covered, 200);
    const Frustum::Footprint fp = frustum.footprint(box);
    // Every pixel it covers is inside its rectangle, which is at most 2 pixels wider on each side
    // (the count samples pixel centres).
    EXPECT_LE(fp.rect.x0, counted.x0);
    EXPECT_LE(fp.rect.y0, counted.y0);
    EXPECT_GE(fp.rect.x1, counted.x1);
    EXPECT_GE(fp.rect.y1, counted.y1);
    EXPECT_GE(fp.rect.x0, counted.x0 - 2);
    EXPECT_GE(fp.rect.y0, counted.y0 - 2);
    EXPECT_LE(fp.rect.x1, counted.x1 + 2);
    EXPECT_LE(fp.rect.y1, counted.y1 + 2);
    // Its area is the covered pixels', up to the pixels along its outline.
    const double outline = 2.0 * ((counted.x1 - counted.x0) + (counted.y1 - counted.y0));
    EXPECT_NEAR(fp.area, double(covered), outline) << covered;
    EXPECT_LE(fp.area, double(fp.rect.area()));
  }
  EXPECT_LT(frustum.footprint(under).rect.area(), c.width * c.height / 2) << "not the whole viewport";
  const Frustum::Footprint none = frustum.footprint(behind);
  EXPECT_TRUE(none.rect.empty());
  EXPECT_EQ(none.area, 0.0);
  // A box around the camera covers the whole viewport, and no more.
  const Frustum::Footprint around = frustum.footprint(Box{{-1000, -1000, -10}, {1000, 1000, 100}});
  EXPECT_EQ(around.rect.area(), c.width * c.height);
  EXPECT_DOUBLE_EQ(around.area, double(c.width * c.height));
}
