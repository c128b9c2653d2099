#include <app/view/Navigator.h>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <cmath>

namespace app {
namespace {

constexpr double kDoubleClickSeconds = 0.4;
constexpr double kDoubleClickPixels = 5;
constexpr double kZoomStep = 0.8;           // a wheel step in keeps 0.8 of the distance to the point
constexpr double kFlyToShare = 0.35;        // a double-click's eye ends 0.35 of the way back
constexpr double kMaxPitch = 1.5533;        // 89 degrees: the view never turns over
constexpr double kMinOrbitElevation = 0.02; // radians above the pivot's horizon

double elevation(const glm::dvec3& v) { return std::asin(std::clamp(v.z / glm::length(v), -1.0, 1.0)); }

glm::dvec3 rotate(const glm::dvec3& v, const glm::dvec3& axis, double angle) {
  return glm::dvec3(glm::rotate(glm::dmat4(1.0), angle, axis) * glm::dvec4(v, 0.0));
}

// The horizontal right of a view direction (east when looking straight down north-up).
glm::dvec3 horizontalRight(const glm::dvec3& forward) {
  const glm::dvec3 r = glm::cross(forward, glm::dvec3(0, 0, 1));
  return glm::length(r) < 1e-9 ? glm::dvec3(1, 0, 0) : glm::normalize(r);
}

double smoothstep(double t) { return t * t * (3 - 2 * t); }

} // namespace

void KeyState::apply(const InputEvent& e) {
  if (e.kind != InputEvent::Kind::Key) {
    return;
  }
  if (e.action == GLFW_PRESS) {
    down_.insert(e.code);
    tapped_.insert(e.code);
    presses_.insert(e.code);
  } else if (e.action == GLFW_RELEASE) {
    down_.erase(e.code);
  }
}

void KeyState::endFrame() {
  tapped_.clear();
  presses_.clear();
}

glm::dvec3 rayThrough(const terrain::Camera& camera, double x, double y) {
  const double tanY = std::tan(0.5 * camera.fovY), aspect = double(camera.width) / double(camera.height);
  const double ndcX = 2.0 * x / camera.width - 1.0, ndcY = 1.0 - 2.0 * y / camera.height;
  return glm::normalize(camera.forward() + camera.right() * (ndcX * tanY * aspect) + camera.trueUp() * (ndcY * tanY));
}

std::optional<glm::dvec3> unproject(const terrain::Camera& camera, double px, double py, float depth) {
  if (!(depth > 0.0f) || !std::isfinite(depth)) {
    return std::nullopt;
  }
  // depth = near / (distance along the view axis), Camera::projection.
  const glm::dvec3 ray = rayThrough(camera, px, py);
  const double along = camera.nearPlane / double(depth);
  return camera.position + ray * (along / glm::dot(ray, camera.forward()));
}

std::optional<glm::dvec3> pickFromDepth(const terrain::Camera& camera, const terrain::Image& image, double x,
                                        double y) {
  const int px = int(std::floor(x)), py = int(std::floor(y));
  if (image.depth.size() != image.pixels() || px < 0 || py < 0 || px >= image.width || py >= image.height) {
    return std::nullopt;
  }
  return unproject(camera, px + 0.5, py + 0.5, image.depth[std::size_t(py) * std::size_t(image.width) + px]);
}

std::optional<glm::dvec2> projectToPixel(const terrain::Camera& camera, const glm::dvec3& p) {
  const glm::dvec4 clip = camera.projection() * camera.view() * glm::dvec4(p, 1.0);
  if (!(clip.w > 0)) {
    return std::nullopt;
  }
  return glm::dvec2((clip.x / clip.w + 1.0) * 0.5 * camera.width, (1.0 - clip.y / clip.w) * 0.5 * camera.height);
}

Navigator::Navigator(const terrain::Camera& home, Clearance clearance, Limits limits)
    : camera_(home), home_(home), clearance_(std::move(clearance)), limits_(limits) {}

void Navigator::setCamera(const terrain::Camera& camera) {
  camera_ = camera;
  flight_.reset();
}

bool Navigator::clear(const terrain::Camera& c) const {
  const auto above = clearance_ ? clearance_(c.position) : std::nullopt;
  return !above || *above >= limits_.minClearance - 1e-9;
}

terrain::Camera Navigator::lifted(terrain::Camera c) const {
  if (const auto above = clearance_ ? clearance_(c.position) : std::nullopt; above && *above < limits_.minClearance) {
    const glm::dvec3 up(0, 0, limits_.minClearance - *above);
    c.position += up;
    c.target += up;
  }
  return c;
}

bool Navigator::handle(const InputEvent& e, const Picker& pick) {
  switch (e.kind) {
  case InputEvent::Kind::Key:
    if (e.code == GLFW_KEY_HOME && e.action == GLFW_PRESS) {
      flyHome();
      return true;
    }
    return false;
  case InputEvent::Kind::Button:
    if (e.action == GLFW_PRESS) {
      press(e, pick);
      return true;
    }
    drag_ = Drag::None;
    return false;
  case InputEvent::Kind::Move:
    if (drag_ != Drag::None) {
      drag(e.x, e.y);
    }
    lastX_ = e.x;
    lastY_ = e.y;
    return drag_ != Drag::None;
  case InputEvent::Kind::Scroll: zoom(e, pick); return true;
  }
  return false;
}

void Navigator::press(const InputEvent& e, const Picker& pick) {
  flight_.reset();
  lastX_ = e.x;
  lastY_ = e.y;
  const std::optional<glm::dvec3> point = pick ? pick(e.x, e.y) : std::nullopt;
  if (e.code == GLFW_MOUSE_BUTTON_LEFT) {
    const bool twice = e.time - lastClickTime_ <= kDoubleClickSeconds &&
                       std::hypot(e.x - lastClickX_, e.y - lastClickY_) <= kDoubleClickPixels;
    lastClickTime_ = twice ? -1e9 : e.time;
    lastClickX_ = e.x;
    lastClickY_ = e.y;
    if (twice && point) {
      drag_ = Drag::None;
      flyTo(*point);
      return;
    }
    drag_ = point ? Drag::Orbit : Drag::Look;
  } else {
    drag_ = point ? Drag::Pan : Drag::None;
  }
  anchor_ = point.value_or(glm::dvec3(0.0));
}

bool Navigator::rotateAbout(const glm::dvec3& pivot, double yaw, double pitch) {
  // Yaw about the vertical through the pivot, then pitch about the view's
  // horizontal right; a step that would turn the view further over, put the
  // eye further below the pivot's horizon (orbiting) or into the ground is
  // halved until it does not. Limits are held against where the camera is:
  // one that starts past a limit (a keyframe looking straight down, a pivot
  // above the eye) may still move back toward it, and yaw.
  const bool orbiting = glm::length(camera_.position - pivot) > 1e-9 && pivot != camera_.position;
  const double pitchNow = std::abs(elevation(camera_.forward()));
  const double eyeNow = orbiting ? elevation(camera_.position - pivot) : 0;
  for (int tries = 0; tries < 6; ++tries, yaw *= 0.5, pitch *= 0.5) {
    terrain::Camera c = camera_;
    const glm::dvec3 z(0, 0, 1);
    c.position = pivot + rotate(c.position - pivot, z, yaw);
    c.target = pivot + rotate(c.target - pivot, z, yaw);
    const glm::dvec3 axis = horizontalRight(c.forward());
    c.position = pivot + rotate(c.position - pivot, axis, pitch);
    c.target = pivot + rotate(c.target - pivot, axis, pitch);
    const double pitchThen = std::abs(elevation(c.forward()));
    const bool pitchOk = pitchThen <= kMaxPitch || pitchThen <= pitchNow + 1e-12;
    const bool eyeOk = !orbiting || elevation(c.position - pivot) >= std::min(kMinOrbitElevation, eyeNow) - 1e-12;
    if (pitchOk && eyeOk && clear(c)) {
      camera_ = c;
      return true;
    }
  }
  return false;
}

void Navigator::drag(double x, double y) {
  const double dx = x - lastX_, dy = y - lastY_;
  const double perPixel = 3.14159265358979 / std::max(camera_.width, 1); // a window's width: half a turn
  switch (drag_) {
  case Drag::Orbit: rotateAbout(anchor_, -dx * perPixel, -dy * perPixel); break;
  case Drag::Look: rotateAbout(camera_.position, -dx * perPixel * 0.5, -dy * perPixel * 0.5); break;
  case Drag::Pan: {
    // The ray through the cursor meets the anchor's horizontal plane at q:
    // moving the camera by anchor - q puts the anchor under the cursor.
    const glm::dvec3 ray = rayThrough(camera_, x, y);
    if (std::abs(ray.z) < 1e-6) {
      break; // along the plane: no ground to hold
    }
    const double along = (anchor_.z - camera_.position.z) / ray.z;
    if (!(along > 0) || along > 50 * glm::length(anchor_ - camera_.position)) {
      break; // beyond the horizon, or so far that a pixel would fling the camera away
    }
    glm::dvec3 shift = anchor_ - (camera_.position + ray * along);
    shift.z = 0;
    terrain::Camera c = camera_;
    c.position += shift;
    c.target += shift;
    camera_ = lifted(c);
    break;
  }
  case Drag::None: break;
  }
}

void Navigator::zoom(const InputEvent& e, const Picker& pick) {
  flight_.reset();
  // Toward the point (over the sky: along the ray, by the height above the
  // ground), keeping the orientation, so the point stays under the cursor.
  glm::dvec3 towards = rayThrough(camera_, e.x, e.y);
  double distance = std::max(50.0, clearance_ ? clearance_(camera_.position).value_or(1000) : 1000.0);
  if (const std::optional<glm::dvec3> point = pick ? pick(e.x, e.y) : std::nullopt) {
    distance = glm::length(*point - camera_.position);
    towards = (*point - camera_.position) / std::max(distance, 1e-12);
  }
  const double wanted = std::clamp(distance * std::pow(kZoomStep, e.scroll),
                                   std::max(limits_.minClearance, 4 * camera_.nearPlane), limits_.maxDistance);
  // < 0: away; zooming in never backs off (closer than the limit already: no move).
  const double move = e.scroll > 0 ? std::max(distance - wanted, 0.0) : std::min(distance - wanted, 0.0);
  // The segment to the point is in the open (the point is the first surface
  // the ray meets); backwards it may not be: the move shrinks until clear.
  for (double share = 1; share > 1e-3; share *= 0.5) {
    terrain::Camera c = camera_;
    c.position += towards * (move * share);
    c.target += towards * (move * share);
    if (clear(c)) {
      camera_ = c;
      return;
    }
  }
}

void Navigator::flyTo(const glm::dvec3& point) {
  const double distance = glm::length(point - camera_.position);
  terrain::Camera to = camera_;
  to.target = point;
  const glm::dvec3 look = distance > 1e-9 ? (point - camera_.position) / distance : camera_.forward();
  to.position = point - look * std::max(distance * kFlyToShare, std::max(limits_.minClearance, 4 * camera_.nearPlane));
  to = lifted(to);
  to.target = point;
  flight_ = Flight{camera_, to, 0, 1.0};
}

void Navigator::flyHome() {
  terrain::Camera to = home_;
  to.width = camera_.width;
  to.height = camera_.height;
  flight_ = Flight{camera_, to, 0, 1.0};
}

bool Navigator::advance(double dt, const KeyState& keys) {
  if (flight_) {
    flight_->t = std::min(1.0, flight_->t + dt / flight_->seconds);
    const double s = smoothstep(flight_->t);
    camera_.position = glm::mix(flight_->from.position, flight_->to.position, s);
    camera_.target = glm::mix(flight_->from.target, flight_->to.target, s);
    camera_ = lifted(camera_); // a straight line between two clear cameras may cross a ridge
    if (flight_->t >= 1.0) {
      camera_ = flight_->to;
      flight_.reset();
    }
  }
  auto key = [&](int k) { return keys.held(k) ? 1.0 : 0.0; };
  const double turnYaw = key(GLFW_KEY_LEFT) - key(GLFW_KEY_RIGHT), turnPitch = key(GLFW_KEY_UP) - key(GLFW_KEY_DOWN);
  const glm::dvec3 forward = camera_.forward(), right = horizontalRight(forward);
  const glm::dvec3 move = (key(GLFW_KEY_W) - key(GLFW_KEY_S)) * forward + (key(GLFW_KEY_D) - key(GLFW_KEY_A)) * right +
                          (key(GLFW_KEY_E) - key(GLFW_KEY_Q)) * glm::dvec3(0, 0, 1);
  if (turnYaw == 0 && turnPitch == 0 && glm::length(move) == 0) {
    return false;
  }
  flight_.reset();
  if (turnYaw != 0 || turnPitch != 0) {
    rotateAbout(camera_.position, 1.2 * dt * turnYaw, 1.2 * dt * turnPitch);
  }
  // Faster the higher above the ground (outside the store: above the datum).
  const double above = clearance_ ? clearance_(camera_.position).value_or(camera_.position.z) : camera_.position.z;
  const double speed = std::max(20.0, 0.5 * above) * (keys.held(GLFW_KEY_LEFT_SHIFT) ? 5 : 1);
  terrain::Camera c = camera_;
  c.position += dt * speed * move;
  c.target += dt * speed * move;
  camera_ = lifted(c);
  return true;
}

} // namespace app
