#pragma once
// Navigator: parterra-view's camera, moved as a globe viewer moves it, from
// input events the window queues (GLFW's callbacks) and applies at the next
// frame, so a key tapped between two frames is never lost.
//
//   left drag         orbit around the terrain point under the cursor at the
//                     press (over the sky: look around the eye)
//   right/middle drag pan: the ground point under the cursor follows it
//   wheel             zoom toward the point under the cursor, which stays
//                     under it; never closer than minClearance to the ground
//   double-click      fly smoothly to the point (it becomes the target)
//   Home              fly back to the start
//   W/S A/D Q/E       the keyboard flight (Shift 5x), arrows turn
//
// The point under the cursor comes from a Picker (the frame's depth buffer:
// pickFromDepth, or the store's heights: GroundProbe::pick), never a guess.
// The ground's clearance comes from the store's leaf heights
// (GroundProbe::clearance). Pure logic over a terrain::Camera: the tests
// drive it with synthetic events. One thread.

#include <terrain/Camera.h>
#include <terrain/Image.h>

#include <functional>
#include <optional>
#include <set>
#include <vector>

namespace app {

// One input event as GLFW reports it (its key, button and action codes).
// Positions are pixels of the rendered frame (x right, y down from the top
// left; the window scales its own into them).
struct InputEvent {
  enum class Kind { Key, Button, Move, Scroll };
  Kind kind = Kind::Move;
  int code = 0;   // Key: GLFW_KEY_*; Button: GLFW_MOUSE_BUTTON_*
  int action = 0; // GLFW_PRESS, GLFW_RELEASE or GLFW_REPEAT
  int mods = 0;   // GLFW_MOD_*
  double x = 0, y = 0;
  double scroll = 0; // Scroll: wheel steps, > 0 away from the user (zoom in)
  double time = 0;   // seconds, any origin (double-clicks)
};

// The events since the last frame, in order; the window's callbacks push.
class EventQueue {
public:
  void push(const InputEvent& e) { events_.push_back(e); }
  std::vector<InputEvent> take() { return std::exchange(events_, {}); }

private:
  std::vector<InputEvent> events_;
};

// The keyboard as the events tell it: which keys are down, and the presses
// since the frame began (a tap inside one frame counts once, and moves for
// that frame).
class KeyState {
public:
  void apply(const InputEvent& e);
  bool down(int key) const { return down_.count(key) > 0; }
  // Down now, or pressed during this frame's events.
  bool held(int key) const { return down(key) || tapped_.count(key) > 0; }
  // Presses of `key` in this frame's events (repeats not counted).
  int presses(int key) const { return int(presses_.count(key)); }
  void endFrame();

private:
  std::set<int> down_, tapped_;
  std::multiset<int> presses_;
};

// The terrain point seen through frame pixel (x, y); none for the sky.
using Picker = std::function<std::optional<glm::dvec3>(double x, double y)>;
// A metric point's height above the ground under it; none outside the store.
using Clearance = std::function<std::optional<double>(const glm::dvec3&)>;

// The metric point a depth-buffer value shows at pixel centre (px, py) of
// the camera's frame (reversed-Z, Camera.h); none for depth 0 (the sky).
std::optional<glm::dvec3> unproject(const terrain::Camera& camera, double px, double py, float depth);
// The point the frame's depth (image.depth, top row first) shows at pixel
// (x, y); none for the sky, outside the frame or without depth.
std::optional<glm::dvec3> pickFromDepth(const terrain::Camera& camera, const terrain::Image& image, double x, double y);
// The ray from the eye through (x, y) of the frame, unit length.
glm::dvec3 rayThrough(const terrain::Camera& camera, double x, double y);
// Where a metric point lands in the frame, pixels; none behind the eye.
std::optional<glm::dvec2> projectToPixel(const terrain::Camera& camera, const glm::dvec3& p);

class Navigator {
public:
  struct Limits {
    double minClearance = 5;  // metres: the eye never comes closer to the ground
    double maxDistance = 1e7; // metres: zooming out stops here from the point
  };
  Navigator(const terrain::Camera& home, Clearance clearance, Limits limits);

  // Applies one event. `pick` sees the frame the user sees (the last drawn).
  // true: the user moved the camera (a path being played stops).
  bool handle(const InputEvent& e, const Picker& pick);
  // Once a frame: the keyboard flight and the flight to a point. true: moved
  // by the keys.
  bool advance(double dt, const KeyState& keys);

  const terrain::Camera& camera() const { return camera_; }
  // The camera from elsewhere (a path played, a resize): replaces it.
  void setCamera(const terrain::Camera& camera);
  // A flight to a point or home is under way.
  bool flying() const { return flight_.has_value(); }
  // Flies to `point`: it becomes the target, the eye 0.35 of the way back
  // along its line of sight (the double-click).
  void flyTo(const glm::dvec3& point);
  void flyHome();

private:
  enum class Drag { None, Orbit, Look, Pan };
  struct Flight {
    terrain::Camera from, to;
    double t = 0, seconds = 1;
  };
  void press(const InputEvent& e, const Picker& pick);
  void drag(double x, double y);
  void zoom(const InputEvent& e, const Picker& pick);
  bool rotateAbout(const glm::dvec3& pivot, double yaw, double pitch);
  // Whether the eye of `c` keeps its clearance (unknown outside the store: yes).
  bool clear(const terrain::Camera& c) const;
  // The camera with its eye raised to the clearance where it is too low.
  terrain::Camera lifted(terrain::Camera c) const;

  terrain::Camera camera_, home_;
  Clearance clearance_;
  Limits limits_;
  Drag drag_ = Drag::None;
  glm::dvec3 anchor_{0.0}; // the orbit's pivot, the pan's ground point
  double lastX_ = 0, lastY_ = 0;
  double lastClickTime_ = -1e9, lastClickX_ = -1e9, lastClickY_ = -1e9;
  std::optional<Flight> flight_;
};

} // namespace app
