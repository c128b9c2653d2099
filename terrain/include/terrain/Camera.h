#pragma once
// Camera and view frustum in a store's metric frame, all in double precision.
//
// The projection is reversed-Z with an infinite far plane: depth 1 at the
// near plane falling towards 0 at infinity. With a float depth buffer this
// keeps terrain hundreds of kilometres away correctly ordered, and it is the
// one depth mapping every rank shares in sort-last compositing (clip space z
// in [0, 1], i.e. glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE)).

#include <glm/glm.hpp>

#include <algorithm>
#include <array>

namespace terrain {

// An axis-aligned box in the metric frame.
struct Box {
  glm::dvec3 lo{0.0};
  glm::dvec3 hi{0.0};
  glm::dvec3 centre() const { return 0.5 * (lo + hi); }
  // Distance from p to the box (0 inside).
  double distance(const glm::dvec3& p) const;
};

// A pixel rectangle [x0, x1) x [y0, y1), y growing downwards from the top row.
struct ScreenRect {
  int x0 = 0;
  int y0 = 0;
  int x1 = 0;
  int y1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  long long area() const { return empty() ? 0 : static_cast<long long>(x1 - x0) * (y1 - y0); }
};

// The overlap of two rectangles; if none, an empty rectangle (zero area).
inline ScreenRect intersect(ScreenRect a, ScreenRect b) {
  const ScreenRect r{std::max(a.x0, b.x0), std::max(a.y0, b.y0), std::min(a.x1, b.x1), std::min(a.y1, b.y1)};
  return r.empty() ? ScreenRect{r.x0, r.y0, r.x0, r.y0} : r;
}

struct Camera {
  glm::dvec3 position{0.0};
  glm::dvec3 target{0.0, 1.0, 0.0}; // the point looked at
  glm::dvec3 up{0.0, 0.0, 1.0};
  double fovY = 0.785398163397448; // vertical field of view, radians (45 degrees)
  int width = 1280;                // viewport, pixels
  int height = 1024;
  double nearPlane = 1.0; // metres

  glm::dvec3 forward() const;
  glm::dvec3 right() const;
  glm::dvec3 trueUp() const;
  glm::dmat4 view() const;
  // Reversed-Z, infinite far plane, depth in [0, 1].
  glm::dmat4 projection() const;
  // The off-axis projection of `window`, a pixel rectangle of the full
  // viewport, onto a framebuffer of the window's size: the same rays as the
  // full projection's through those pixels. (The renderer draws a window
  // with the full projection and a scissor instead, which is pixel-exact;
  // this is for callers with a window-sized framebuffer.)
  glm::dmat4 projection(const ScreenRect& window) const;
  // Pixels per metre of error at distance d, per the viewport height and fov.
  double pixelsPerMetre(double distance) const;
};

// The view frustum as five inward planes (left, right, bottom, top, near);
// the far plane is at infinity. Immutable after construction.
class Frustum {
public:
  explicit Frustum(const Camera& camera);
  // The frustum of the rays through `window`, a pixel rectangle of the
  // camera's full viewport (a sort-first strip): culling against it keeps
  // what can cover the window's pixels. Level of detail still uses the full
  // viewport (Camera::pixelsPerMetre), so it agrees across windows.
  Frustum(const Camera& camera, const ScreenRect& window);
  // False only when the box lies wholly outside one plane (conservative).
  bool intersects(const Box& box) const;
  // What a box covers on screen: the projection of its part in front of the
  // near plane (where GL clips), within the viewport.
  struct Footprint {
    ScreenRect rect; // its bounding rectangle, whole pixels (empty when none of it is in front)
    double area = 0; // pixels of the viewport inside the projection (a convex polygon)
  };
  Footprint footprint(const Box& box) const;
  // footprint(box).rect.
  ScreenRect screenRect(const Box& box) const;

private:
  std::array<glm::dvec4, 5> planes_;
  Camera camera_;
  glm::dmat4 viewProjection_;
};

} // namespace terrain
