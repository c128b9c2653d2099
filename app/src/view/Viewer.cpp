#include <app/view/Viewer.h>

#include <app/FrameLoop.h>
#include <app/RankColours.h>
#include <app/Run.h>
#include <app/view/Ground.h>
#include <app/view/Navigator.h>
#include <app/view/Overlay.h>

#include <loadbalance/Balancer.h>
#include <terrain/gl/ImageFile.h>
#include <terrain/gl/OffscreenContext.h>
#include <terrain/gl/Palette.h>

#define GLFW_INCLUDE_NONE // GL comes from our entry-point table
#include <GLFW/glfw3.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>

namespace app {
namespace {

void* lookup(const char* name) { return reinterpret_cast<void*>(glfwGetProcAddress(name)); }

// The window (rank 0): GLFW started, and ended when this goes. Its
// callbacks queue every key, button, cursor and wheel event, in frame
// pixels, for the next frame (nothing is polled, so a tap is never lost).
struct Window {
  GLFWwindow* handle = nullptr;
  bool started = false;
  EventQueue events;
  int frameWidth = 0, frameHeight = 0; // the rendered frame's pixels, which events are given in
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
    frameWidth = width;
    frameHeight = height;
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    handle = glfwCreateWindow(width, height, "parterra-view", nullptr, nullptr);
    if (handle == nullptr) {
      return "GLFW cannot open an OpenGL 4.5 core window";
    }
    glfwMakeContextCurrent(handle);
    glfwSwapInterval(0);
    listen();
    return "";
  }
  // The cursor in frame pixels.
  std::array<double, 2> cursor() const {
    double x = 0, y = 0;
    glfwGetCursorPos(handle, &x, &y);
    return toFrame(x, y);
  }

private:
  static Window& of(GLFWwindow* w) { return *static_cast<Window*>(glfwGetWindowUserPointer(w)); }
  std::array<double, 2> toFrame(double x, double y) const {
    int ww = 0, wh = 0;
    glfwGetWindowSize(handle, &ww, &wh);
    return {x * frameWidth / std::max(ww, 1), y * frameHeight / std::max(wh, 1)};
  }
  void push(InputEvent e) {
    if (e.kind != InputEvent::Kind::Key) {
      const auto [x, y] = e.kind == InputEvent::Kind::Move ? toFrame(e.x, e.y) : cursor();
      e.x = x;
      e.y = y;
    }
    e.time = glfwGetTime();
    events.push(e);
  }
  void listen() {
    glfwSetWindowUserPointer(handle, this);
    glfwSetKeyCallback(handle, [](GLFWwindow* w, int key, int, int action, int mods) {
      of(w).push({InputEvent::Kind::Key, key, action, mods});
    });
    glfwSetMouseButtonCallback(handle, [](GLFWwindow* w, int button, int action, int mods) {
      of(w).push({InputEvent::Kind::Button, button, action, mods});
    });
    glfwSetCursorPosCallback(handle, [](GLFWwindow* w, double x, double y) {
      of(w).push({InputEvent::Kind::Move, 0, 0, 0, x, y});
    });
    glfwSetScrollCallback(handle, [](GLFWwindow* w, double, double dy) {
      InputEvent e{InputEvent::Kind::Scroll};
      e.scroll = dy;
      of(w).push(e);
    });
  }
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

// The overlay's lines of the keys and what they toggle (H shows them).
std::string keysLine(const Session& s, bool help) {
  if (!help) {
    return "\n[H] keys and toggles";
  }
  const char* oneRank = s.parallelRun() ? " (one rank only)" : "";
  auto on = [](bool b) { return b ? "on" : "off"; };
  std::ostringstream text;
  text << "\nleft drag orbit, right drag pan, wheel zoom, double-click fly to, Home start; W/S A/D Q/E move, arrows "
          "turn, Shift faster"
       << "\n[1] wireframe " << on(s.options.wireframe) << "  [2] LOD colours " << on(s.options.lodColours)
       << "  [3] bounds " << on(s.options.tileBounds) << "  [F] freeze " << on(s.options.freezeSelection) << oneRank
       << "  [R] ROI " << on(s.showRoi) << "  [C] codec " << on(s.showCodec) << oneRank << "  [4] ranks "
       << on(s.rankColours) << "  [M] meshes " << (s.options.adaptiveMeshes ? "adaptive" : "full") << oneRank
       << "  [K] keyframe  [P] screenshot  [Space] play/pause  [,/.] step  [H] hide";
  return text.str();
}

// The toggles' keys, once a frame (each press counts, however short).
void toggle(Session& s, const KeyState& keys) {
  auto flips = [&](int key) { return keys.presses(key) % 2 == 1; };
  s.options.wireframe ^= flips(GLFW_KEY_1);
  s.options.lodColours ^= flips(GLFW_KEY_2);
  s.options.tileBounds ^= flips(GLFW_KEY_3);
  s.rankColours ^= flips(GLFW_KEY_4);
  s.showRoi ^= flips(GLFW_KEY_R);
  s.showCodec ^= flips(GLFW_KEY_C);
  if (!s.parallelRun()) { // every rank selects from the camera, with the run's meshes
    s.options.adaptiveMeshes ^= flips(GLFW_KEY_M);
    s.options.freezeSelection ^= flips(GLFW_KEY_F);
  }
}

// Rank 0's camera and what it knows around it: the navigation, the ground,
// the path played (--path) and the keyframes recorded (K).
struct Cockpit {
  Cockpit(Session& s, const terrain::Camera& start)
      : ground(*s.run.store),
        navigator(
            start, [this](const glm::dvec3& p) { return ground.clearance(p); }, limitsFor(*s.run.store)),
        drawn(start) {}
  static Navigator::Limits limitsFor(const terrain::TileStore& store) {
    const auto& b = store.manifest().metricBounds;
    Navigator::Limits limits;
    limits.maxDistance = 20 * std::max({b[3] - b[0], b[4] - b[1], b[5] - b[2], 1000.0});
    return limits;
  }
  Ground ground;
  Navigator navigator;
  KeyState keys;
  terrain::Camera drawn;                  // the camera of the frame on screen: picks see it
  terrain::Image frame;                   // under mpirun: the composited frame on screen (its depth, if it has one)
  bool playing = false;                   // --path: advancing a frame each frame
  int pathFrame = 0;                      // --path: the frame of the path shown
  bool help = false;                      // H: the keys' lines
  bool shown = false;                     // --path: its first frame has been drawn
  std::vector<terrain::Camera> keyframes; // K
  std::string recorded;                   // what K last said
};

// The terrain point under frame pixel (x, y) of the frame on screen: the
// renderer's depth alone; under mpirun the composite's depth where it has
// one, else (rank 0 receives colour alone: CompositorOptions::rootDepth)
// the store's heights.
std::optional<glm::dvec3> pick(Session& s, Cockpit& c, double x, double y) {
  if (x < 0 || y < 0 || x >= s.config.width || y >= s.config.height) {
    return std::nullopt;
  }
  if (!s.parallelRun()) {
    const int px = int(x), py = int(y);
    const terrain::Image one = s.run.renderer->readBack({px, py, px + 1, py + 1}, true);
    return one.depth.empty() ? std::nullopt : unproject(c.drawn, px + 0.5, py + 0.5, one.depth[0]);
  }
  if (!c.frame.depth.empty()) {
    return pickFromDepth(c.drawn, c.frame, x, y);
  }
  return c.ground.march(c.drawn.position, rayThrough(c.drawn, x, y), Cockpit::limitsFor(*s.run.store).maxDistance);
}

// K: the camera as a keyframe; the file (--record) rewritten whole each time.
void recordKeyframe(Session& s, Cockpit& c) {
  c.keyframes.push_back(c.navigator.camera());
  const std::string text = c.ground.keyframeFile(c.keyframes, "recorded in parterra-view");
  if (auto written = terrain::writeFileAtomically(s.view.recordPath, text); !written) {
    c.recorded = "keyframe " + std::to_string(c.keyframes.size()) + " not written: " + written.error();
    std::fprintf(stderr, "parterra-view: error: %s\n", c.recorded.c_str());
    return;
  }
  c.recorded = std::to_string(c.keyframes.size()) + " keyframes in " + s.view.recordPath +
               " (parterra-render STORE --path " + s.view.recordPath + ")";
  std::printf("parterra-view: keyframe %zu written to %s\n", c.keyframes.size(), s.view.recordPath.c_str());
}

// This frame's events, in order: the navigation, the keys of the session.
// false: Esc.
bool applyEvents(Session& s, Cockpit& c) {
  const Picker picker = [&](double x, double y) { return pick(s, c, x, y); };
  for (const InputEvent& e : s.window.events.take()) {
    c.keys.apply(e);
    if (c.navigator.handle(e, picker)) {
      c.playing = false; // the user took the camera
    }
  }
  if (c.keys.presses(GLFW_KEY_ESCAPE) > 0) {
    return false;
  }
  toggle(s, c.keys);
  c.help ^= c.keys.presses(GLFW_KEY_H) % 2 == 1;
  for (int k = 0; k < c.keys.presses(GLFW_KEY_K); ++k) {
    recordKeyframe(s, c);
  }
  if (s.view.playPath) {
    const int last = std::max(s.config.frames - 1, 0),
              step = c.keys.presses(GLFW_KEY_PERIOD) - c.keys.presses(GLFW_KEY_COMMA);
    c.playing ^= c.keys.presses(GLFW_KEY_SPACE) % 2 == 1;
    if (step != 0) {
      c.playing = false;
    }
    const int next = std::clamp(c.pathFrame + step + (c.playing && c.shown ? 1 : 0), 0, last);
    c.shown = true; // the path's first frame is drawn before it advances
    if (step != 0 || c.playing || c.keys.presses(GLFW_KEY_SPACE) > 0) {
      c.pathFrame = next;
      c.navigator.setCamera(
          s.run.path->at(last > 0 ? double(c.pathFrame) / last : 0.0, s.config.width, s.config.height));
    }
    c.playing = c.playing && c.pathFrame < last;
  }
  return true;
}

// The overlay over the frame just drawn: the text, the compass, the scale
// bar (where the view's centre meets the ground) and the legend.
OverlayContent overlayContent(Session& s, Cockpit& c, const std::string& frameText) {
  OverlayContent content;
  const terrain::Camera& camera = c.drawn;
  const auto [cx, cy] = s.window.cursor();
  std::ostringstream text;
  text << frameText << "\n" << cameraReadout(camera, c.ground) << "\n" << cursorReadout(pick(s, c, cx, cy), c.ground);
  if (s.view.playPath) {
    text << "\npath " << s.config.path << ": frame " << c.pathFrame + 1 << "/" << s.config.frames
         << (c.playing ? " playing" : " paused");
  }
  if (!c.recorded.empty()) {
    text << "\n" << c.recorded;
  }
  text << keysLine(s, c.help);
  content.text = text.str();
  content.headingDegrees = headingDegrees(camera);
  if (const auto centre = pick(s, c, 0.5 * s.config.width, 0.5 * s.config.height)) {
    const double along = glm::dot(*centre - camera.position, camera.forward());
    content.metresPerPixel = 2 * along * std::tan(0.5 * camera.fovY) / camera.height;
  }
  if (s.options.lodColours) {
    content.legendTitle = "levels";
    for (int l = 0; l < s.run.store->grid().levels; ++l) {
      content.legend.push_back({std::to_string(l), terrain::gl::kLevelColours[std::size_t(l) % 8]});
    }
  } else if (s.rankColours) {
    content.legendTitle = "ranks";
    const int ranks = s.parallelRun() ? s.tool.ranks : s.view.previewRanks;
    for (int r = 0; r < ranks; ++r) {
      content.legend.push_back({std::to_string(r), terrain::gl::kRankColours[std::size_t(r) % 8]});
    }
  }
  return content;
}

// P or the last scripted frame: the frame, or with --screenshot-overlay the window as shown.
int screenshot(Session& s, const terrain::gl::Image& frame, int fbw, int fbh, bool scripted) {
  const terrain::Image shown = s.view.screenshotOverlay ? s.overlay->readWindow(fbw, fbh) : terrain::Image{};
  if (auto r = terrain::gl::writePng(s.view.screenshotOverlay ? shown : frame, s.view.screenshot); !r) {
    std::fprintf(stderr, "parterra-view: error: %s\n", r.error().c_str());
    return scripted ? 1 : 0; // a scripted run's screenshot is its output
  }
  std::printf("wrote %s\n", s.view.screenshot.c_str());
  return 0;
}

// Rank 0's frames until the window closes, Esc, or view.frames are drawn.
int fly(Session& s) {
  GLFWwindow* const w = s.window.handle;
  Cockpit c(s, s.run.path->at(0.0, s.config.width, s.config.height));
  c.playing = s.view.playPath;
  c.help = s.view.showHelp;
  auto last = std::chrono::steady_clock::now();
  std::size_t reported = 0; // the pool's read errors said so far
  int status = 0;
  double fps = 0;
  for (int frame = 0; glfwWindowShouldClose(w) == 0; ++frame) {
    glfwPollEvents();
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::min(0.25, std::chrono::duration<double>(now - last).count());
    last = now;
    fps = 0.9 * fps + 0.1 * (dt > 0 ? 1.0 / dt : 0.0);
    if (!applyEvents(s, c)) {
      break;
    }
    if (c.navigator.advance(dt, c.keys)) {
      c.playing = false;
    }
    const bool shot = c.keys.presses(GLFW_KEY_P) > 0;
    c.keys.endFrame();
    int fbw = 0, fbh = 0;
    glfwGetFramebufferSize(w, &fbw, &fbh);
    const bool lastFrame = s.view.frames > 0 && frame + 1 >= s.view.frames;
    terrain::gl::Image image;
    c.drawn = c.navigator.camera();
    const FrameText text = s.parallelRun() ? drawParallel(s, c.drawn, frame, fbw, fbh, &c.frame)
                                           : drawAlone(s, c.drawn, fbw, fbh, shot || lastFrame ? &image : nullptr);
    std::ostringstream head;
    head.precision(1);
    head << std::fixed << "parterra-view  " << fps << " fps" << text.overlay << text.preview;
    if (s.rankColours && !text.perRank.empty()) {
      head << "\n" << text.perRank;
    }
    s.overlay->draw(layoutOverlay(overlayContent(s, c, head.str()), fbw, fbh), fbw, fbh);
    if (shot || lastFrame) {
      status = std::max(status, screenshot(s, s.parallelRun() ? c.frame : image, fbw, fbh, lastFrame));
    }
    glfwSwapBuffers(w);
    if (lastFrame && !text.preview.empty()) {
      std::printf("%s\n", text.preview.substr(1).c_str()); // scripted runs see what the overlay showed
    }
    if (lastFrame && !text.perRank.empty() && (s.rankColours || s.parallelRun())) {
      std::printf("%s\n", text.perRank.c_str());
    }
    if (lastFrame) { // where the scripted run ended
      std::printf("%s\n", cameraReadout(c.drawn, c.ground).c_str());
      if (s.view.playPath) {
        std::printf("path %s: frame %d/%d\n", s.config.path.c_str(), c.pathFrame + 1, s.config.frames);
      }
    }
    // A tile that cannot be read is drawn from an ancestor or not at all: say which, once each.
    const std::vector<std::string> errors = s.run.cache->errors();
    for (; reported < errors.size(); ++reported) {
      std::fprintf(stderr, "parterra-view: warning: %s\n", errors[reported].c_str());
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
