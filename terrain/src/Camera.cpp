#include <terrain/Camera.h>

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

namespace terrain {

double Box::distance(const glm::dvec3& p) const {
  const glm::dvec3 q = glm::clamp(p, lo, hi);
  return glm::length(p - q);
}

glm::dvec3 Camera::forward() const { return glm::normalize(target - position); }

glm::dvec3 Camera::right() const {
  glm::dvec3 r = glm::cross(forward(), up);
  if (glm::length(r) < 1e-12) { // looking straight along `up`: any right will do
    r = glm::cross(forward(), glm::dvec3(0.0, 1.0, 0.0));
  }
  return glm::normalize(r);
}

glm::dvec3 Camera::trueUp() const { return glm::cross(right(), forward()); }

glm::dmat4 Camera::view() const {
  const glm::dvec3 f = forward(), r = right(), u = trueUp();
  glm::dmat4 m(1.0);
  m[0][0] = r.x;
  m[1][0] = r.y;
  m[2][0] = r.z;
  m[0][1] = u.x;
  m[1][1] = u.y;
  m[2][1] = u.z;
  m[0][2] = -f.x;
  m[1][2] = -f.y;
  m[2][2] = -f.z;
  m[3][0] = -glm::dot(r, position);
  m[3][1] = -glm::dot(u, position);
  m[3][2] = glm::dot(f, position);
  return m;
}

glm::dmat4 Camera::projection() const {
  const double t = 1.0 / std::tan(0.5 * fovY);
  const double aspect = double(width) / double(height);
  glm::dmat4 p(0.0);
  p[0][0] = t / aspect;
  p[1][1] = t;
  // Reversed-Z, infinite far: z_clip = near, w_clip = -z_eye, so depth = near / distance.
  p[2][3] = -1.0;
  p[3][2] = nearPlane;
  return p;
}

glm::dmat4 Camera::projection(const ScreenRect& window) const {
  // Scale and shift clip space so the window's NDC range maps to [-1, 1].
  const double W = width, H = height;
  const double l = 2.0 * window.x0 / W - 1.0, r = 2.0 * window.x1 / W - 1.0;
  const double t = 1.0 - 2.0 * window.y0 / H, b = 1.0 - 2.0 * window.y1 / H;
  glm::dmat4 crop(1.0);
  crop[0][0] = 2.0 / (r - l);
  crop[1][1] = 2.0 / (t - b);
  crop[3][0] = -(r + l) / (r - l);
  crop[3][1] = -(t + b) / (t - b);
  return crop * projection();
}

double Camera::pixelsPerMetre(double distance) const {
  return double(height) / (2.0 * std::max(distance, nearPlane) * std::tan(0.5 * fovY));
}

Frustum::Frustum(const Camera& camera) : Frustum(camera, ScreenRect{0, 0, camera.width, camera.height}) {}

Frustum::Frustum(const Camera& camera, const ScreenRect& window)
    : camera_(camera), viewProjection_(camera.projection() * camera.view()) {
  const glm::dvec3 f = camera.forward(), r = camera.right(), u = camera.trueUp();
  const double tanY = std::tan(0.5 * camera.fovY);
  const double tanX = tanY * double(camera.width) / double(camera.height);
  auto plane = [&](const glm::dvec3& n) {
    const glm::dvec3 unit = glm::normalize(n);
    return glm::dvec4(unit, -glm::dot(unit, camera.position));
  };
  // The window's edges in normalised device coordinates; a ray's direction
  // is f + r tanX x + u tanY y, inside when left <= x <= right, bottom <= y <= top.
  const double left = 2.0 * window.x0 / camera.width - 1.0, right = 2.0 * window.x1 / camera.width - 1.0;
  const double top = 1.0 - 2.0 * window.y0 / camera.height, bottom = 1.0 - 2.0 * window.y1 / camera.height;
  planes_[0] = plane(r - f * (tanX * left));
  planes_[1] = plane(f * (tanX * right) - r);
  planes_[2] = plane(u - f * (tanY * bottom));
  planes_[3] = plane(f * (tanY * top) - u);
  planes_[4] = glm::dvec4(f, -glm::dot(f, camera.position) - camera.nearPlane);
}

bool Frustum::intersects(const Box& box) const {
  for (const auto& p : planes_) {
    // The box corner furthest along the plane normal.
    const glm::dvec3 v(p.x >= 0 ? box.hi.x : box.lo.x, p.y >= 0 ? box.hi.y : box.lo.y, p.z >= 0 ? box.hi.z : box.lo.z);
    if (glm::dot(glm::dvec3(p), v) + p.w < 0) {
      return false;
    }
  }
  return true;
}

namespace {

using Point = glm::dvec2;

double cross(const Point& o, const Point& a, const Point& b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

// The convex hull of `p`, counter-clockwise (Andrew's monotone chain).
std::vector<Point> convexHull(std::vector<Point> p) {
  std::sort(p.begin(), p.end(), [](const Point& a, const Point& b) { return a.x < b.x || (a.x == b.x && a.y < b.y); });
  if (p.size() < 3) {
    return p;
  }
  std::vector<Point> hull(2 * p.size());
  std::size_t k = 0;
  for (const Point& q : p) { // lower
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], q) <= 0) {
      --k;
    }
    hull[k++] = q;
  }
  for (std::size_t i = p.size() - 1, lower = k + 1; i-- > 0;) { // upper
    while (k >= lower && cross(hull[k - 2], hull[k - 1], p[i]) <= 0) {
      --k;
    }
    hull[k++] = p[i];
  }
  hull.resize(k - 1);
  return hull;
}

// `polygon` (convex) cut to the half-plane where `inside` holds, `at`
// giving the crossing of an edge (Sutherland-Hodgman, one edge).
template <typename Inside, typename At>
std::vector<Point> clipped(const std::vector<Point>& polygon, Inside inside, At at) {
  std::vector<Point> out;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const Point& a = polygon[i];
    const Point& b = polygon[(i + 1) % polygon.size()];
    if (inside(a)) {
      out.push_back(a);
    }
    if (inside(a) != inside(b)) {
      out.push_back(at(a, b));
    }
  }
  return out;
}

double area(const std::vector<Point>& polygon) {
  double twice = 0;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const Point& a = polygon[i];
    const Point& b = polygon[(i + 1) % polygon.size()];
    twice += a.x * b.y - b.x * a.y;
  }
  return 0.5 * std::abs(twice);
}

} // namespace

Frustum::Footprint Frustum::footprint(const Box& box) const {
  // The box clipped to the near plane (w >= near, as GL clips it) is a
  // convex solid whose corners are the box's corners in front of the plane
  // and its edges' crossings of it; its projection is the convex hull of
  // those corners' projections.
  std::array<glm::dvec4, 8> clip;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 p((c & 1) != 0 ? box.hi.x : box.lo.x, (c & 2) != 0 ? box.hi.y : box.lo.y,
                       (c & 4) != 0 ? box.hi.z : box.lo.z);
    clip[std::size_t(c)] = viewProjection_ * glm::dvec4(p, 1.0);
  }
  const double near = camera_.nearPlane;
  const double W = camera_.width, H = camera_.height;
  auto project = [&](const glm::dvec4& q) { return Point((q.x / q.w * 0.5 + 0.5) * W, (0.5 - q.y / q.w * 0.5) * H); };
  std::vector<Point> points;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec4& a = clip[std::size_t(c)];
    if (a.w >= near) {
      points.push_back(project(a));
    }
    for (const int axis : {1, 2, 4}) { // the edges from c to its neighbours above it
      if ((c & axis) != 0) {
        continue;
      }
      const glm::dvec4& b = clip[std::size_t(c | axis)];
      if ((a.w >= near) != (b.w >= near)) {
        const double t = (near - a.w) / (b.w - a.w);
        glm::dvec4 q = a + t * (b - a);
        q.w = near;
        points.push_back(project(q));
      }
    }
  }
  Footprint f;
  if (points.empty()) {
    return f;
  }
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const Point& p : points) {
    x0 = std::min(x0, p.x);
    x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y);
    y1 = std::max(y1, p.y);
  }
  auto clampTo = [](double v, int hi) { return static_cast<int>(std::clamp(v, 0.0, double(hi))); };
  f.rect = ScreenRect{clampTo(std::floor(x0), camera_.width), clampTo(std::floor(y0), camera_.height),
                      clampTo(std::ceil(x1), camera_.width), clampTo(std::ceil(y1), camera_.height)};
  std::vector<Point> hull = convexHull(std::move(points));
  auto cut = [&](int axis, double edge, bool below) {
    hull = clipped(
        hull, [&](const Point& p) { return below ? p[axis] <= edge : p[axis] >= edge; },
        [&](const Point& a, const Point& b) {
          const double t = (edge - a[axis]) / (b[axis] - a[axis]);
          return a + t * (b - a);
        });
  };
  cut(0, 0.0, false);
  cut(0, W, true);
  cut(1, 0.0, false);
  cut(1, H, true);
  f.area = hull.size() >= 3 ? std::min(area(hull), W * H) : 0.0; // rounding may not take it past the viewport
  return f;
}

ScreenRect Frustum::screenRect(const Box& box) const { return footprint(box).rect; }

} // namespace terrain
