#include <app/view/Viewer.h>

#include <app/FrameLoop.h>
#include <app/RankColours.h>
#include <app/Run.h>
#include <app/view/Overlay.h>

#include <loadbalance/Balancer.h>
#include <terrain/gl/ImageFile.h>
#include <terrain/gl/OffscreenContext.h>

#define GLFW_INCLUDE_NONE // GL comes from our entry-point table
#include <GLFW/glfw3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>

namespace app {
namespace {

void* lookup(const char* name) { return reinterpret_cast<void*>(glfwGetProcAddress(name)); }

// The window (rank 0): GLFW started, and ended when this goes.
struct Window {
  GLFWwindow* handle = nullptr;
  bool started = false;
  Window() = default;
  Window(const Window&) = delete;
  Window& operator=(const Window&) = delete;
  ~Window() {
    if (handle != nullptr) {
      glfwDestroyWindow(handle);
    }
    if (started) {
      glfwTerminate();
    }
  }
  // An OpenGL 4.5 core window, current on this thread; "" or why not.
  std::string open(int width, int height) {
    if (glfwInit() == 0) {
      return "GLFW cannot start (no display? try xvfb-run -a)";
    }
    started = true;
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    handle = glfwCreateWindow(width, height, "parterra-view", nullptr, nullptr);
    if (handle == nullptr) {
      return "GLFW cannot open an OpenGL 4.5 core window";
    }
    glfwMakeContextCurrent(handle);
    glfwSwapInterval(0);
    return "";
  }
};

// The keyboard, polled once a frame: whether a key is down, and presses
// (edge-triggered: once per press).
class Keys {
public:
  explicit Keys(GLFWwindow* window) : window_(window) {}
  bool down(int key) const { return glfwGetKey(window_, key) == GLFW_PRESS; }
  bool pressed(int key) {
    const bool isDown = down(key);
    const bool edge = isDown && !previous_[key];
    previous_[key] = isDown;
    return edge;
  }

private:
  GLFWwindow* window_;
  bool previous_[GLFW_KEY_LAST + 1] = {};
};

// The camera the keys and the mouse fly: W/S A/D Q/E move (faster the
// higher above the terrain, Shift 5x), arrows or a left drag look.
class KeyFlight {
public:
  KeyFlight(GLFWwindow* window, const terrain::Camera& start, double minHeight)
      : window_(window), camera_(start), minHeight_(minHeight) {
    const glm::dvec3 look = start.forward();
    yaw_ = std::atan2(look.y, look.x);
    pitch_ = std::asin(std::clamp(look.z, -1.0, 1.0));
    glfwGetCursorPos(window, &lastX_, &lastY_);
  }
  const terrain::Camera& camera() const { return camera_; }
  void step(const Keys& keys, double dt) {
    const double turn = 1.2 * dt;
    yaw_ += (keys.down(GLFW_KEY_LEFT) ? turn : 0) - (keys.down(GLFW_KEY_RIGHT) ? turn : 0);
    pitch_ += (keys.down(GLFW_KEY_UP) ? turn : 0) - (keys.down(GLFW_KEY_DOWN) ? turn : 0);
    double mx = 0, my = 0;
    glfwGetCursorPos(window_, &mx, &my);
    if (glfwGetMouseButton(window_, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS) {
      yaw_ -= (mx - lastX_) * 0.004;
      pitch_ -= (my - lastY_) * 0.004;
    }
    lastX_ = mx;
    lastY_ = my;
    pitch_ = std::clamp(pitch_, -1.55, 1.55);
    const glm::dvec3 forward(std::cos(pitch_) * std::cos(yaw_), std::cos(pitch_) * std::sin(yaw_), std::sin(pitch_));
    const glm::dvec3 right = glm::normalize(glm::cross(forward, glm::dvec3(0, 0, 1)));
    double speed = std::max(20.0, 0.5 * (camera_.position.z - minHeight_));
    if (keys.down(GLFW_KEY_LEFT_SHIFT)) {
      speed *= 5;
    }
    auto key = [&](int k) { return keys.down(k) ? 1.0 : 0.0; };
    camera_.position += dt * speed *
                        ((key(GLFW_KEY_W) - key(GLFW_KEY_S)) * forward + (key(GLFW_KEY_D) - key(GLFW_KEY_A)) * right +
                         (key(GLFW_KEY_E) - key(GLFW_KEY_Q)) * glm::dvec3(0, 0, 1));
    camera_.target = camera_.position + forward;
  }

private:
  GLFWwindow* window_;
  terrain::Camera camera_;
  double minHeight_;
  double yaw_ = 0, pitch_ = 0, lastX_ = 0, lastY_ = 0;
};

// What one rank holds for the session, destroyed in reverse order (the GL
// objects before the renderer, the renderer before its context).
struct Session {
  Session(const Tool& t, const ViewOptions& v) : tool(t), view(v), config(v.config), setup(runOptions(v.config)) {}
  const Tool& tool;
  const ViewOptions& view;
  const RunConfig config;
  const RunOptions setup;
  bool parallelRun() const { return tool.comm != nullptr; }

  // Declared first, destroyed last: the window's context outlives every GL
  // object of the session.
  Window window;                                  // rank 0
  std::optional<terrain::gl::Functions> windowGl; // rank 0
  Run run; // the store and the path; the other ranks' context; the cache and the renderer
  const terrain::gl::Functions* gl = nullptr;
  std::optional<Overlay> overlay;
  std::optional<FramePresenter> presenter;
  std::unique_ptr<ParallelRenderer> flight;

  // The toggles, as the session starts and as the keys change them.
  terrain::gl::RenderOptions options;
  bool rankColours = false, showRoi = false, showCodec = false;
  // Rank colours alone: the shares view.previewRanks ranks would draw this frame.
  std::unique_ptr<loadbalance::Balancer> previewBalancer;
  std::vector<double> shareTriangles;
};

// Rank 0 draws into the window's context; the other ranks offscreen.
bool openContext(Session& s) {
  std::string error;
  const int width = s.config.width, height = s.config.height;
  if (s.tool.rank == 0) {
    error = s.window.open(width, height);
    if (error.empty()) {
      auto gl = terrain::gl::Functions::load(lookup);
      if (gl) {
        s.windowGl = *gl;
        s.gl = &*s.windowGl;
      } else {
        error = gl.error();
      }
    }
  } else {
    auto context = terrain::gl::OffscreenContext::create(
        width, height,
        {terrain::gl::parseContextApi(s.config.gl).value(), s.config.gpu >= 0 ? s.config.gpu : s.tool.localRank});
    if (context) {
      s.run.context = std::move(*context);
      s.gl = &s.run.context->gl();
    } else {
      error = "--gl " + s.config.gl + ": " + context.error();
    }
  }
  return s.tool.everyRankOk(error);
}

// The RAM pool, the renderer and (rank 0) the overlay; every rank then holds
// the coarse levels, whatever share it draws.
bool openRenderer(Session& s) {
  const int width = s.config.width, height = s.config.height;
  s.run.cache = std::make_unique<terrain::TileCache>(*s.run.store, s.setup.cache);
  auto renderer = terrain::gl::TerrainRenderer::create(*s.gl, *s.run.store, *s.run.cache, width, height);
  std::string error = renderer ? "" : renderer.error();
  if (s.tool.rank == 0 && renderer) {
    auto program = Overlay::buildProgram(*s.gl);
    if (program) {
      s.overlay.emplace(*s.gl, *program);
      if (s.parallelRun()) {
        s.presenter.emplace(*s.gl, width, height);
      }
    } else {
      error = "overlay: " + program.error();
    }
  }
  if (!s.tool.everyRankOk(error)) {
    return false;
  }
  s.run.renderer = std::move(*renderer);
  if (const auto primed = s.run.renderer->prime(s.config.primeBudget, s.options);
      primed.tiles > 0 && s.tool.rank == 0) {
    std::fprintf(stderr,
                 "parterra-view: before the first frame: levels 0-%d (%d tiles, %.1f MiB) on the GPU in %.0f ms\n",
                 primed.levels - 1, primed.tiles, double(primed.bytes) / 1048576.0, primed.ms);
  }
  return true;
}

// The session's toggles at the start: the flags' and the configuration's.
void startToggles(Session& s) {
  s.options = s.setup.render;
  s.options.wireframe = s.view.wireframe;
  s.options.lodColours = s.view.lodColours;
  s.options.tileBounds = s.view.tileBounds;
  s.options.freezeSelection = s.view.freezeSelection;
  s.rankColours = s.config.rankColours;
  s.showRoi = s.config.roi;
  s.showCodec = s.view.showCodec;
}

// Alone, rank colours tint the shares the preview's balancer gives
// view.previewRanks ranks (the frame's own split is never drawn).
void previewShares(Session& s) {
  s.previewBalancer = loadbalance::makeBalancer(loadbalance::parseBalancer(s.config.balancer).value());
  s.options.tints = [&s](const std::vector<terrain::RenderTile>& tiles) {
    terrain::gl::RenderOptions::Tints tints;
    s.shareTriangles.assign(std::size_t(s.view.previewRanks), 0.0);
    if (!s.rankColours) {
      return tints;
    }
    RankColourPreview preview = previewRankColours(tiles, s.config.mode, *s.previewBalancer, s.view.previewRanks,
                                                   s.config.tileParts, s.config.width, s.config.height);
    s.shareTriangles = std::move(preview.triangles);
    return std::move(preview.tints);
  };
}

// What a frame shows beside the picture: the overlay's text and, for
// scripted runs, what they print after the last frame.
struct FrameText {
  std::string overlay, preview, perRank;
};

// Every rank draws its share of this frame; rank 0 shows the composite.
FrameText drawParallel(Session& s, const terrain::Camera& camera, int frame, int fbw, int fbh,
                       terrain::gl::Image* keep) {
  parallel::DrawToggles t;
  t.wireframe = s.options.wireframe;
  t.lodColours = s.options.lodColours;
  t.tileBounds = s.options.tileBounds;
  t.rankColours = s.rankColours;
  t.roi = s.showRoi;
  s.flight->setToggles(t);
  bool stopped = false;
  auto drawn = s.flight->renderFrame(s.flight->header(frame, camera), stopped);
  if (!drawn) {
    std::fprintf(stderr, "parterra-view: error: rank 0: %s\n", drawn.error().c_str());
    s.tool.comm->abort(1);
  }
  s.presenter->present(drawn->image, fbw, fbh);
  const ParallelLines lines = parallelLines(*drawn, s.config);
  FrameText text;
  text.overlay = "  " + lines.text + "\nrank 0: " + frameLine(drawn->ranks.front().frame);
  text.perRank = trianglesPerRank(s.tool.ranks, parallel::modeName(s.config.mode), s.config.balancer, lines.triangles);
  if (keep != nullptr) {
    *keep = std::move(drawn->image);
  }
  return text;
}

// Rank 0 alone draws the frame in the window.
FrameText drawAlone(Session& s, const terrain::Camera& camera, int fbw, int fbh, terrain::gl::Image* keep) {
  terrain::gl::TerrainRenderer& r = *s.run.renderer;
  const auto stats = s.config.complete ? r.renderComplete(camera, s.options, keep) : r.render(camera, s.options, keep);
  FrameText text;
  text.preview = previewLine(r, s.config.width, s.config.height, s.showRoi, s.showCodec, *s.view.previewCodec);
  r.blitTo(0, fbw, fbh);
  std::ostringstream out;
  out.precision(1);
  out << std::fixed << "  draw " << stats.drawMs << " ms\n" << frameLine(stats) << "\ntiles per level:";
  for (const int n : stats.tilesPerLevel) {
    out << " " << n;
  }
  text.overlay = out.str();
  if (s.rankColours) {
    text.perRank =
        trianglesPerRank(s.view.previewRanks, parallel::modeName(s.config.mode), s.config.balancer, s.shareTriangles);
  }
  return text;
}

// The overlay's line of the keys and what they toggle.
std::string keysLine(const Session& s) {
  const char* oneRank = s.parallelRun() ? " (one rank only)" : "";
  auto on = [](bool b) { return b ? "on" : "off"; };
  std::ostringstream text;
  text << "\n[1] wireframe " << on(s.options.wireframe) << "  [2] LOD colours " << on(s.options.lodColours)
       << "  [3] bounds " << on(s.options.tileBounds) << "  [F] freeze " << on(s.options.freezeSelection) << oneRank
       << "  [R] ROI " << on(s.showRoi) << "  [C] codec " << on(s.showCodec) << oneRank << "  [4] ranks "
       << on(s.rankColours) << "  [M] meshes " << (s.options.adaptiveMeshes ? "adaptive" : "full") << oneRank
       << "  [P] screenshot";
  return text.str();
}

// The toggles' keys, once a frame.
void toggle(Session& s, Keys& keys) {
  s.options.wireframe ^= keys.pressed(GLFW_KEY_1);
  s.options.lodColours ^= keys.pressed(GLFW_KEY_2);
  s.options.tileBounds ^= keys.pressed(GLFW_KEY_3);
  s.rankColours ^= keys.pressed(GLFW_KEY_4);
  s.showRoi ^= keys.pressed(GLFW_KEY_R);
  s.showCodec ^= keys.pressed(GLFW_KEY_C);
  if (!s.parallelRun()) { // every rank selects from the camera, with the run's meshes
    s.options.adaptiveMeshes ^= keys.pressed(GLFW_KEY_M);
    s.options.freezeSelection ^= keys.pressed(GLFW_KEY_F);
  }
}

// Rank 0's frames until the window closes, Esc, or view.frames are drawn.
int fly(Session& s) {
  GLFWwindow* const w = s.window.handle;
  const auto& levels = s.run.store->manifest().levelStats;
  KeyFlight flight(w, s.run.path->at(0.0, s.config.width, s.config.height),
                   levels.empty() ? 0.0 : levels.back().minHeight);
  Keys keys(w);
  auto last = std::chrono::steady_clock::now();
  std::size_t reported = 0; // the pool's read errors said so far
  int status = 0;
  terrain::gl::Image image;
  double fps = 0;
  for (int frame = 0; glfwWindowShouldClose(w) == 0; ++frame) {
    glfwPollEvents();
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::min(0.25, std::chrono::duration<double>(now - last).count());
    last = now;
    fps = 0.9 * fps + 0.1 * (dt > 0 ? 1.0 / dt : 0.0);
    if (keys.down(GLFW_KEY_ESCAPE)) {
      break;
    }
    toggle(s, keys);
    const bool shot = keys.pressed(GLFW_KEY_P);
    flight.step(keys, dt);
    int fbw = 0, fbh = 0;
    glfwGetFramebufferSize(w, &fbw, &fbh);
    const bool lastFrame = s.view.frames > 0 && frame + 1 >= s.view.frames;
    terrain::gl::Image* keep = shot || lastFrame ? &image : nullptr;
    const FrameText text = s.parallelRun() ? drawParallel(s, flight.camera(), frame, fbw, fbh, keep)
                                           : drawAlone(s, flight.camera(), fbw, fbh, keep);
    std::ostringstream overlay;
    overlay.precision(1);
    overlay << std::fixed << "parterra-view  " << fps << " fps" << text.overlay << keysLine(s) << text.preview;
    if (s.rankColours && !text.perRank.empty()) {
      overlay << "\n" << text.perRank;
    }
    s.overlay->draw(overlay.str(), fbw, fbh);
    glfwSwapBuffers(w);
    if (lastFrame && !text.preview.empty()) {
      std::printf("%s\n", text.preview.substr(1).c_str()); // scripted runs see what the overlay showed
    }
    if (lastFrame && !text.perRank.empty() && (s.rankColours || s.parallelRun())) {
      std::printf("%s\n", text.perRank.c_str());
    }
    // A tile that cannot be read is drawn from an ancestor or not at all: say which, once each.
    const std::vector<std::string> errors = s.run.cache->errors();
    for (; reported < errors.size(); ++reported) {
      std::fprintf(stderr, "parterra-view: warning: %s\n", errors[reported].c_str());
    }
    if (shot || lastFrame) {
      if (auto r = terrain::gl::writePng(image, s.view.screenshot); !r) {
        std::fprintf(stderr, "parterra-view: error: %s\n", r.error().c_str());
        status = lastFrame ? 1 : status; // a scripted run's screenshot is its output
      } else {
        std::printf("wrote %s\n", s.view.screenshot.c_str());
      }
    }
    if (lastFrame) {
      break;
    }
  }
  return status;
}

// Under mpirun: this rank's part of the parallel frames; the ranks other
// than 0 draw their shares until rank 0's window closes. false: a rank
// could not make it (rank 0 said why).
bool openParallel(Session& s) {
  auto made = parallelRenderer(*s.tool.comm, *s.run.renderer, *s.run.cache, s.config, s.options);
  if (!s.tool.everyRankOk(made ? "" : made.error())) {
    return false;
  }
  s.flight = std::move(*made);
  if (s.tool.rank == 0) {
    std::fprintf(stderr, "parterra-view: %s on %d ranks, %s, %s\n",
                 std::string(parallel::modeName(s.config.mode)).c_str(), s.tool.ranks, s.config.balancer.c_str(),
                 std::string(s.flight->compositorName()).c_str());
  }
  return true;
}

int follow(Session& s) {
  if (auto followed = followFrames(*s.flight); !followed) {
    std::fprintf(stderr, "parterra-view: error: rank %d: %s\n", s.tool.rank, followed.error().c_str());
    s.tool.comm->abort(1);
  }
  for (const std::string& e : s.run.cache->errors()) {
    std::fprintf(stderr, "parterra-view: warning: rank %d: %s\n", s.tool.rank, e.c_str());
  }
  return 0;
}

} // namespace

int view(const Tool& tool, const ViewOptions& view) {
  Session s(tool, view);
  startToggles(s);
  if (!openStore(tool, view.storePath, s.config, s.run) || !openContext(s) || !openRenderer(s)) {
    return 1;
  }
  if (!s.parallelRun()) {
    previewShares(s);
    const int status = fly(s);
    // As parterra-render: frames that lack tiles the store could not give are a failed run.
    if (const std::string failed = readFailures(*s.run.cache); !failed.empty()) {
      std::fprintf(stderr, "parterra-view: error: %s\n", failed.c_str());
      return 1;
    }
    return status;
  }
  if (!openParallel(s)) {
    return 1;
  }
  int status = 0;
  if (tool.rank != 0) {
    status = follow(s);
  } else {
    status = fly(s);
    s.flight->stop(); // the other ranks' followFrames return
  }
  return tool.everyRankOk(readFailures(*s.run.cache)) ? status : 1;
}

} // namespace app
