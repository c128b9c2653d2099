// parterra-view: fly over a tile store in a window (GLFW), with a statistics
// overlay. Under mpirun the ranks draw each frame together, as
// parterra-render's do (parallel::ParallelRenderer): rank 0 flies the camera
// from the keys, draws its share in the window's context and shows the
// composited frame; the other ranks draw theirs offscreen. Keys: W/S forward/back, A/D sideways, Q/E down/up, arrows or
// mouse drag to look, Shift faster; 1 wireframe, 2 LOD colours, 3 tile
// bounds, 4 rank colours (the share each of N ranks would draw under a
// balancer that needs no history: static or lod-aware), M full grids
// instead of adaptive meshes, F freeze the selection, R what region-of-interest read-back and
// C what the image codec (--codec) would do with this frame on a rank of a
// parallel run, P screenshot, Esc quit.

#include <app/FrameLoop.h>
#include <app/RankColours.h>
#include <app/Run.h>
#include <app/RunConfig.h>
#include <app/Tool.h>
#include <parallel/Codec.h>
#include <parallel/MpiCommunicator.h>
#include <parallel/PixelRegion.h>
#include <parallel/Roi.h>
#include <parallel/render/ParallelRenderer.h>

#include <loadbalance/Balancer.h>
#include <loadbalance/RenderingSet.h>
#include <terrain/CameraPath.h>
#include <terrain/Process.h>
#include <terrain/TileCache.h>
#include <terrain/TileStore.h>
#include <terrain/gl/ImageFile.h>
#include <terrain/gl/OffscreenContext.h>
#include <terrain/gl/TerrainRenderer.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#define GLFW_INCLUDE_NONE // GL comes from our entry-point table
#include <GLFW/glfw3.h>
#include <stb_easy_font.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <new>
#include <optional>
#include <sstream>

namespace {

void* lookup(const char* name) { return reinterpret_cast<void*>(glfwGetProcAddress(name)); }

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

// The overlay's ROI and codec lines for the frame just drawn (empty when
// both are off): what a rank of a parallel run would read back and send.
std::string previewLine(terrain::gl::TerrainRenderer& renderer, int width, int height, bool roi, bool codec,
                        parallel::CodecId codecId) {
  std::ostringstream out;
  out.precision(1);
  out << std::fixed;
  const terrain::ScreenRect full{0, 0, width, height};
  std::vector<terrain::ScreenRect> rects{full};
  if (roi) {
    const auto start = std::chrono::steady_clock::now();
    parallel::RegionsOfInterest found =
        parallel::regionsOfInterest(renderer.occupancy(full, parallel::roiBlock), full, width, height);
    rects = std::move(found.rects);
    out << "\nROI: " << rects.size() << " rectangles, " << 100.0 * double(found.pixels) / double(full.area())
        << " % of the frame, " << msSince(start) << " ms";
  }
  if (codec) {
    parallel::PartialImage partial{width, height, {}};
    for (const auto& r : rects) {
      terrain::Image im = renderer.readBack(r, true);
      partial.regions.push_back({r, std::move(im.rgba), std::move(im.depth)});
    }
    double raw = 0;
    for (const auto& r : partial.regions) {
      raw += double(parallel::rawBytes(r));
    }
    const auto start = std::chrono::steady_clock::now();
    const auto bytes = parallel::toBytes(partial, {codecId, {0, 0, 0, 255}});
    const double encodeMs = msSince(start);
    const auto decodeStart = std::chrono::steady_clock::now();
    const auto decoded = parallel::parsePartialImage(bytes);
    const double decodeMs = msSince(decodeStart);
    out << "\ncodec " << parallel::codecFor(codecId).name() << ": ratio "
        << (bytes.empty() ? 0.0 : raw / double(bytes.size())) << ", code " << encodeMs << " ms, decode " << decodeMs
        << " ms" << (decoded ? "" : " (does not decode!)");
  }
  return out.str();
}

// Text overlay: stb_easy_font quads drawn as triangles in pixel coordinates.
class Overlay {
public:
  static constexpr const char* kVertexShader =
      "#version 450 core\nlayout(location=0) in vec2 p; uniform vec2 uSize;\n"
      "void main(){ gl_Position = vec4(p.x / uSize.x * 2.0 - 1.0, 1.0 - p.y / uSize.y * 2.0, 0, 1); }\n";
  static constexpr const char* kFragmentShader =
      "#version 450 core\nuniform vec3 uColour; out vec4 c; void main(){ c = vec4(uColour, 1); }\n";
  // `program`: buildProgram(gl, kVertexShader, kFragmentShader).
  Overlay(const terrain::gl::Functions& gl, GLuint program) : gl_(gl), program_(program) {
    gl.GenVertexArrays(1, &vao_);
    gl.GenBuffers(1, &vbo_);
    gl.BindVertexArray(vao_);
    gl.BindVertexBuffer(0, vbo_, 0, 2 * sizeof(float));
    gl.VertexAttribFormat(0, 2, GL_FLOAT, GL_FALSE, 0);
    gl.VertexAttribBinding(0, 0);
    gl.EnableVertexAttribArray(0);
    gl.BindVertexArray(0);
  }
  void draw(const std::string& text, int width, int height) {
    std::vector<float> triangles;
    float y = 8;
    std::istringstream lines(text);
    std::string line;
    std::vector<char> quads(100000);
    while (std::getline(lines, line)) {
      const int n = stb_easy_font_print(8, y, line.data(), nullptr, quads.data(), static_cast<int>(quads.size()));
      for (int q = 0; q < n; ++q) {
        const auto* v = reinterpret_cast<const float*>(quads.data() + std::size_t(q) * 64); // 4 vertices of 16 bytes
        for (const int k : {0, 1, 2, 0, 2, 3}) {
          triangles.push_back(v[k * 4] * 2.0f); // scaled 2x for legibility
          triangles.push_back(v[k * 4 + 1] * 2.0f);
        }
      }
      y += 12;
    }
    gl_.Viewport(0, 0, width, height);
    gl_.Disable(GL_DEPTH_TEST);
    gl_.Disable(GL_CULL_FACE); // text quads wind either way
    gl_.UseProgram(program_);
    gl_.Uniform2f(gl_.GetUniformLocation(program_, "uSize"), float(width), float(height));
    gl_.Uniform3f(gl_.GetUniformLocation(program_, "uColour"), 1.0f, 1.0f, 0.85f);
    gl_.BindVertexArray(vao_);
    gl_.BindBuffer(GL_ARRAY_BUFFER, vbo_);
    gl_.BufferData(GL_ARRAY_BUFFER, GLsizeiptr(triangles.size() * sizeof(float)), triangles.data(), GL_STREAM_DRAW);
    gl_.DrawArrays(GL_TRIANGLES, 0, GLsizei(triangles.size() / 2));
    gl_.BindVertexArray(0);
  }

private:
  const terrain::gl::Functions& gl_;
  GLuint program_ = 0, vao_ = 0, vbo_ = 0;
};

// The overlay's line of what one renderer drew and holds.
std::string frameLine(const terrain::FrameStats& s) {
  std::ostringstream text;
  text.precision(1);
  text << std::fixed << s.triangles << " triangles, max error " << s.maxScreenError << " px, " << s.fetchPending
       << " pending, RAM " << double(s.ramBytes) / 1048576.0 << " MiB, GPU " << double(s.gpuBytes) / 1048576.0
       << " MiB";
  return text.str();
}

// The overlay's line of the triangles each rank draws (or would draw).
template <typename Counts>
std::string trianglesPerRank(int rankCount, std::string_view mode, std::string_view balancer, const Counts& counts) {
  std::ostringstream text;
  text << rankCount << " ranks, " << mode << ", " << balancer << ": triangles per rank";
  for (const auto n : counts) {
    text << " " << std::int64_t(n);
  }
  return text.str();
}

// The overlay's lines for a frame the ranks of a parallel run drew together
// (rank 0's statistics and every rank's line), and, for scripted runs, the
// triangles each rank drew.
struct ParallelLines {
  std::string text;
  std::vector<std::int64_t> triangles; // per rank
};

ParallelLines parallelLines(const parallel::ParallelFrame& frame, const app::RunConfig& config) {
  ParallelLines out;
  double sent = 0, roiPixels = 0;
  std::int64_t substitutions = 0;
  for (const parallel::RankStats& r : frame.ranks) {
    out.triangles.push_back(r.frame.triangles);
    sent += double(r.composite.bytesSent);
    roiPixels += double(r.composite.roiPixels);
    substitutions += r.frame.substitutions;
  }
  const terrain::FrameStats& mine = frame.ranks.front().frame;
  const parallel::CompositeStats& composited = frame.ranks.front().composite;
  const double windows = double(config.width) * double(config.height) *
                         (config.mode == parallel::Mode::SortLast ? double(frame.ranks.size()) : 1.0);
  std::ostringstream text;
  text.precision(1);
  text << std::fixed << frame.ranks.size() << " ranks, " << parallel::modeName(config.mode) << ", " << config.balancer
       << ": frame " << mine.frameMs << " ms wall, " << frame.virtualFrameMs << " ms virtual ("
       << config.linkBandwidth / 1e6 << " MB/s links)\ncompositor " << composited.compositor << ", codec "
       << composited.codec;
  if (composited.codecRatio > 0) {
    text << " (ratio " << composited.codecRatio << ")";
  }
  text << ", read back " << 100.0 * roiPixels / windows << " % of the windows, " << sent / 1e6 << " MB sent, "
       << substitutions << " substitutions\ntriangles per rank:";
  for (const std::int64_t t : out.triangles) {
    text << " " << t;
  }
  out.text = text.str();
  return out;
}

// A frame composited by the ranks, shown in the window: uploaded into a
// texture and blitted upside down (the image's rows run top first, GL's
// bottom up). Made and destroyed with the window's context current.
class FramePresenter {
public:
  FramePresenter(const terrain::gl::Functions& gl, int width, int height) : gl_(gl), width_(width), height_(height) {
    gl.GenTextures(1, &texture_);
    gl.BindTexture(GL_TEXTURE_2D, texture_);
    gl.TexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA8, width, height);
    gl.GenFramebuffers(1, &framebuffer_);
    gl.BindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
    gl.FramebufferTexture2D(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, texture_, 0);
    gl.BindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  }
  ~FramePresenter() {
    gl_.DeleteFramebuffers(1, &framebuffer_);
    gl_.DeleteTextures(1, &texture_);
  }
  FramePresenter(const FramePresenter&) = delete;
  FramePresenter& operator=(const FramePresenter&) = delete;
  // Into the window's framebuffer of `fbw` x `fbh` pixels; an image of another size is not shown.
  void present(const terrain::Image& image, int fbw, int fbh) const {
    if (image.width != width_ || image.height != height_) {
      return;
    }
    gl_.BindTexture(GL_TEXTURE_2D, texture_);
    gl_.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    gl_.TexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, image.rgba.data());
    gl_.BindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
    gl_.BindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
    gl_.BlitFramebuffer(0, 0, width_, height_, 0, fbh, fbw, 0, GL_COLOR_BUFFER_BIT, GL_LINEAR);
    gl_.BindFramebuffer(GL_FRAMEBUFFER, 0);
  }

private:
  const terrain::gl::Functions& gl_;
  int width_, height_;
  GLuint texture_ = 0, framebuffer_ = 0;
};

// The window (rank 0): GLFW started, and ended when this goes.
struct Window {
  GLFWwindow* handle = nullptr;
  bool started = false;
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

// NOLINTNEXTLINE(readability-function-size): over 120 lines, to split (doc/architecture.md)
int run(int argc, char** argv, parallel::Communicator* comm) {
  const app::Tool tool("parterra-view", comm);
  const int rank = tool.rank, ranks = tool.ranks, localRank = tool.localRank;
  CLI::App app{"parterra-view: fly over a tile store in a window; under mpirun the ranks draw each frame together "
               "(rank 0 shows it). Keys: W/S A/D Q/E move, arrows or mouse drag look, Shift faster, 1 wireframe, 2 "
               "LOD colours, 3 tile bounds, 4 rank colours, M full grids (not adaptive meshes), F freeze selection, "
               "R ROI, C codec, P screenshot, Esc quit."};
  std::string storePath, screenshot = "parterra-view.png", toggles;
  int width = 1280, height = 1024, frames = 0;
  double threshold = 1.0;
  bool complete = false;
  app.add_option("store", storePath, "Tile store directory")->required();
  auto* widthOption =
      app.add_option("--width", width, "Window width, pixels")->check(CLI::Range(16, 16384))->capture_default_str();
  auto* heightOption =
      app.add_option("--height", height, "Window height, pixels")->check(CLI::Range(16, 16384))->capture_default_str();
  auto* thresholdOption =
      app.add_option("--threshold", threshold, "Screen-space error threshold, pixels (0: full resolution)")
          ->check(CLI::Range(0.0, 1000.0))
          ->capture_default_str();
  std::string primeBudget = "8M";
  auto* primeOption = app.add_option("--prime-budget", primeBudget,
                                     "Coarsest whole levels read and kept on the GPU before the first frame, so no "
                                     "frame is empty (0: none)")
                          ->capture_default_str();
  app.add_option("--screenshot", screenshot, "Where P (and --frames) writes the frame")->capture_default_str();
  app.add_option("--frames", frames,
                 "Quit after N frames, writing a screenshot (scripted runs, tests); 0: until the window closes")
      ->check(CLI::Range(0, 100000000))
      ->capture_default_str();
  app.add_flag("--complete", complete,
               "Draw each frame only once every tile it wants is on the GPU (slow; scripted comparisons)");
  app.add_option("--toggle", toggles,
                 "Toggles to start with: any of wireframe,lod,bounds,ranks,full,freeze,roi,codec (comma-separated)");
  int previewRanks = 4;
  std::string modeName = "sort-last", balancerName = "lod-aware";
  auto* ranksOption = app.add_option("--ranks", previewRanks,
                                     "Rank colours ([4], --toggle ranks) alone: ranks that would share the frame "
                                     "(1..8); under mpirun, mpirun's -n")
                          ->check(CLI::Range(1, 8))
                          ->capture_default_str();
  auto* modeOption = app.add_option("--mode", modeName,
                                    "sort-last (data ranges) or sort-first (strips): under mpirun how the ranks split "
                                    "each frame; alone, what rank colours show")
                         ->check(CLI::IsMember({"sort-last", "sort-first"}))
                         ->capture_default_str();
  auto* balancerOption = app.add_option("--balancer", balancerName,
                                        "static, lod-aware, time-based or cache-aware; alone (rank colours) static "
                                        "or lod-aware, the others need a parallel run's times")
                             ->check(CLI::IsMember({"static", "lod-aware", "time-based", "cache-aware"}))
                             ->capture_default_str();
  std::string codecName = "lz4";
  auto* codecOption =
      app.add_option("--codec", codecName,
                     "Image codec: alone, what the C overlay measures on the frame (lz4); under mpirun, "
                     "the run's (as parterra-render --codec, auto included; default none)")
          ->capture_default_str();
  std::string configPath;
  std::vector<std::string> settings;
  app.add_option("--config", configPath,
                 "Under mpirun: run configuration, TOML (configs/, doc/configs.md); the flags above override it");
  app.add_option("--set", settings,
                 "Under mpirun: KEY=VALUE of the run configuration (doc/configs.md), e.g. compositor=binary-swap; "
                 "overrides the file and the flags")
      ->take_all();
  // Every rank reaches the parse's end with its own outcome: an error on one
  // rank ends every rank.
  if (const int status = tool.parse(app, argc, argv); status >= 0) {
    return status;
  }
  if (!std::isfinite(threshold)) { // CLI::Range lets NaN through
    return tool.fail("--threshold: expected a number of pixels in 0..1000, got " + std::to_string(threshold));
  }
  const auto primeBytes = terrain::parseBytes(primeBudget);
  if (!primeBytes) {
    return tool.fail("--prime-budget: expected a byte size such as 8M (K, M, G, T: powers of 1024; 0: none), got '" +
                     primeBudget + "'");
  }
  terrain::gl::RenderOptions options;
  bool showRoi = false, showCodec = false, rankColours = false, fullMeshes = false;
  std::istringstream toggleList(toggles);
  for (std::string name; std::getline(toggleList, name, ',');) {
    if (name == "wireframe") {
      options.wireframe = true;
    } else if (name == "lod") {
      options.lodColours = true;
    } else if (name == "bounds") {
      options.tileBounds = true;
    } else if (name == "ranks") {
      rankColours = true;
    } else if (name == "full") {
      fullMeshes = true;
    } else if (name == "freeze") {
      options.freezeSelection = true;
    } else if (name == "roi") {
      showRoi = true;
    } else if (name == "codec") {
      showCodec = true;
    } else if (!name.empty()) {
      return tool.fail("--toggle: unknown '" + name +
                       "' (expected wireframe, lod, bounds, ranks, full, freeze, roi, codec)");
    }
  }

  // Under mpirun: the run configuration in three layers, each over the one
  // before: the file (over configs.md's defaults) or, without one, sort-last
  // and lod-aware; the flags given; --set.
  const bool parallelRun = comm != nullptr;
  app::RunConfig config;
  std::optional<parallel::CodecId> previewCodec;
  if (parallelRun) {
    if (ranksOption->count() > 0) {
      return tool.fail("--ranks: under mpirun the ranks are mpirun's -n (" + std::to_string(ranks) + ")");
    }
    if (options.freezeSelection) {
      return tool.fail("--toggle freeze: one rank only (under mpirun every rank selects from the camera)");
    }
    // A file on each rank's node: every rank says how its load went.
    std::string loadError;
    if (configPath.empty()) {
      config.mode = parallel::Mode::SortLast;
      config.balancer = "lod-aware";
    } else if (auto loaded = app::loadRunConfig(configPath); loaded) {
      config = *loaded;
    } else {
      loadError = loaded.error();
    }
    if (!tool.everyRankOk(loadError)) {
      return 1;
    }
    struct Flag {
      bool given;
      std::string name; // for messages
      const char* key;
      std::string text;
    };
    char thresholdText[32];
    std::snprintf(thresholdText, sizeof thresholdText, "%.17g", threshold); // every digit the flag had
    const Flag flags[] = {
        {widthOption->count() + heightOption->count() > 0, widthOption->count() > 0 ? "--width" : "--height",
         "render.size",
         std::to_string(widthOption->count() > 0 ? width : config.width) + "x" +
             std::to_string(heightOption->count() > 0 ? height : config.height)},
        {thresholdOption->count() > 0, "--threshold", "render.threshold", thresholdText},
        {primeOption->count() > 0, "--prime-budget", "render.prime_budget", primeBudget},
        {modeOption->count() > 0, "--mode", "mode", modeName},
        {balancerOption->count() > 0, "--balancer", "balancer", balancerName},
        {codecOption->count() > 0, "--codec", "codec", codecName},
        {complete, "--complete", "render.complete", "true"},
        {fullMeshes, "--toggle full", "render.meshes", "full"},
        {rankColours, "--toggle ranks", "render.rank_colours", "true"},
        {showRoi, "--toggle roi", "roi", "true"},
    };
    for (const Flag& f : flags) {
      if (f.given) {
        if (auto set = app::setRunConfigField(config, f.key, f.text); !set) {
          return tool.fail(f.name + ": " + set.error());
        }
      }
    }
    for (const std::string& s : settings) {
      const auto eq = s.find('=');
      if (eq == std::string::npos || eq == 0) {
        return tool.fail("--set " + s + ": expected KEY=VALUE, e.g. compositor=binary-swap");
      }
      if (auto set = app::setRunConfigField(config, s.substr(0, eq), s.substr(eq + 1)); !set) {
        return tool.fail("--set " + s + ": " + set.error());
      }
    }
    auto checked = app::checkRunConfig(config, ranks);
    if (!tool.everyRankOk(
            checked ? "" : (configPath.empty() ? "" : configPath + " with the flags given: ") + checked.error()) ||
        !tool.agree("run configuration", app::formatRunConfig(config))) {
      return 1;
    }
    width = config.width;
    height = config.height;
  } else {
    if (!configPath.empty() || !settings.empty()) {
      return tool.fail(std::string(configPath.empty() ? "--set" : "--config") +
                       ": configures a parallel run; start parterra-view under mpirun (mpirun -n N parterra-view ...)");
    }
    if (balancerName != "static" && balancerName != "lod-aware") {
      return tool.fail("--balancer " + balancerName +
                       ": alone, rank colours show static or lod-aware (time-based and cache-aware need a parallel "
                       "run's times: mpirun -n N parterra-view, or parterra-render --rank-colours)");
    }
    const auto codec = parallel::codecByName(codecName);
    if (!codec || codecName == "auto") {
      return tool.fail("--codec: " +
                       (codec ? std::string("auto picks per frame in parallel runs; name one codec") : codec.error()));
    }
    previewCodec = *codec;
  }
  const app::RunOptions setup = app::runOptions(config);
  if (parallelRun) {
    const bool wireframe = options.wireframe, lod = options.lodColours, bounds = options.tileBounds;
    options = setup.render;
    options.wireframe = wireframe;
    options.lodColours = lod;
    options.tileBounds = bounds;
  } else {
    options.selection.pixelThreshold = threshold;
    options.adaptiveMeshes = !fullMeshes;
  }
  auto balancer = loadbalance::makeBalancer(balancerName); // rank colours alone
  if (!balancer) {
    return tool.fail("--balancer: " + balancer.error());
  }
  // Every step that can fail on some rank ends together on all of them:
  // once the ranks draw, only rank 0's stop() or an abort ends them.
  auto everyRankOk = [&](const std::string& error) { return tool.everyRankOk(error); };

  auto store = terrain::TileStore::open(storePath);
  if (!everyRankOk(store ? "" : store.error()) || !tool.agree("store", app::storeIdentity(*store))) {
    return 1;
  }
  // Start where the Turn path starts.
  const auto path = terrain::CameraPath::builtin("turn", store->manifest());
  if (!everyRankOk(path ? "" : path.error())) {
    return 1;
  }
  // Rank 0 draws into the window's context; the other ranks offscreen.
  Window window;
  std::unique_ptr<terrain::gl::OffscreenContext> offscreen;
  std::optional<terrain::gl::Functions> windowGl;
  std::string contextError;
  if (rank == 0) {
    contextError = window.open(width, height);
    if (contextError.empty()) {
      auto gl = terrain::gl::Functions::load(lookup);
      if (gl) {
        windowGl = *gl;
      } else {
        contextError = gl.error();
      }
    }
  } else {
    auto context = terrain::gl::OffscreenContext::create(
        width, height, {terrain::gl::parseContextApi(config.gl).value(), config.gpu >= 0 ? config.gpu : localRank});
    if (context) {
      offscreen = std::move(*context);
    } else {
      contextError = "--gl " + config.gl + ": " + context.error();
    }
  }
  if (!everyRankOk(contextError)) {
    return 1;
  }
  const terrain::gl::Functions& gl = rank == 0 ? *windowGl : offscreen->gl();
  terrain::TileCache cache(*store, parallelRun ? setup.cache : terrain::CacheOptions{});
  auto renderer = terrain::gl::TerrainRenderer::create(gl, *store, cache, width, height);
  std::string rendererError = renderer ? "" : renderer.error();
  std::optional<Overlay> overlay;
  std::optional<FramePresenter> presenter;
  if (rank == 0 && renderer) {
    auto overlayProgram = terrain::gl::buildProgram(gl, Overlay::kVertexShader, Overlay::kFragmentShader);
    if (overlayProgram) {
      overlay.emplace(gl, *overlayProgram);
      if (parallelRun) {
        presenter.emplace(gl, width, height);
      }
    } else {
      rendererError = "overlay: " + overlayProgram.error();
    }
  }
  if (!everyRankOk(rendererError)) {
    return 1;
  }
  // Every rank holds the coarse levels, whatever share it draws.
  if (const auto primed = (*renderer)->prime(parallelRun ? config.primeBudget : *primeBytes, options);
      primed.tiles > 0 && rank == 0) {
    std::fprintf(stderr,
                 "parterra-view: before the first frame: levels 0-%d (%d tiles, %.1f MiB) on the GPU in %.0f ms\n",
                 primed.levels - 1, primed.tiles, double(primed.bytes) / 1048576.0, primed.ms);
  }
  std::unique_ptr<parallel::ParallelRenderer> flight;
  if (parallelRun) {
    auto made = app::parallelRenderer(*comm, **renderer, cache, config, options);
    if (!everyRankOk(made ? "" : made.error())) {
      return 1;
    }
    flight = std::move(*made);
    if (rank != 0) {
      // The other ranks draw their shares until rank 0's window closes.
      if (auto followed = app::followFrames(*flight); !followed) {
        std::fprintf(stderr, "parterra-view: error: rank %d: %s\n", rank, followed.error().c_str());
        comm->abort(1);
      }
      for (const std::string& e : cache.errors()) {
        std::fprintf(stderr, "parterra-view: warning: rank %d: %s\n", rank, e.c_str());
      }
      return 0;
    }
    std::fprintf(stderr, "parterra-view: %s on %d ranks, %s, %s\n",
                 std::string(parallel::modeName(config.mode)).c_str(), ranks, config.balancer.c_str(),
                 std::string(flight->compositorName()).c_str());
  }
  // Rank colours alone: the shares `previewRanks` ranks would draw this frame.
  std::vector<double> shareTriangles;
  if (!parallelRun) {
    options.tints = [&](const std::vector<terrain::RenderTile>& tiles) {
      terrain::gl::RenderOptions::Tints tints;
      shareTriangles.assign(std::size_t(previewRanks), 0.0);
      if (!rankColours) {
        return tints;
      }
      app::RankColourPreview preview = app::previewRankColours(
          tiles, modeName == "sort-first" ? parallel::Mode::SortFirst : parallel::Mode::SortLast, **balancer,
          previewRanks, config.tileParts, width, height);
      shareTriangles = std::move(preview.triangles);
      return std::move(preview.tints);
    };
  }
  terrain::Camera camera = path->at(0.0, width, height);
  const glm::dvec3 look = camera.forward();
  double yaw = std::atan2(look.y, look.x), pitch = std::asin(std::clamp(look.z, -1.0, 1.0));
  const auto& levels = store->manifest().levelStats;
  const double minHeight = levels.empty() ? 0.0 : levels.back().minHeight;

  GLFWwindow* const w = window.handle;
  bool previous[GLFW_KEY_LAST + 1] = {};
  auto pressed = [&](int key) { // edge-triggered
    const bool down = glfwGetKey(w, key) == GLFW_PRESS;
    const bool edge = down && !previous[key];
    previous[key] = down;
    return edge;
  };
  if (parallelRun) {
    rankColours = config.rankColours;
    showRoi = config.roi;
  }
  double lastX = 0, lastY = 0;
  glfwGetCursorPos(w, &lastX, &lastY);
  auto last = std::chrono::steady_clock::now();
  std::size_t reported = 0; // the pool's read errors said so far
  int status = 0;
  terrain::gl::Image image;
  int frame = 0;
  double fps = 0;
  while (glfwWindowShouldClose(w) == 0) {
    glfwPollEvents();
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::min(0.25, std::chrono::duration<double>(now - last).count());
    last = now;
    fps = 0.9 * fps + 0.1 * (dt > 0 ? 1.0 / dt : 0.0);
    if (glfwGetKey(w, GLFW_KEY_ESCAPE) == GLFW_PRESS) {
      break;
    }
    options.wireframe ^= pressed(GLFW_KEY_1);
    options.lodColours ^= pressed(GLFW_KEY_2);
    options.tileBounds ^= pressed(GLFW_KEY_3);
    rankColours ^= pressed(GLFW_KEY_4);
    showRoi ^= pressed(GLFW_KEY_R);
    showCodec ^= pressed(GLFW_KEY_C);
    if (!parallelRun) { // every rank selects from the camera, with the run's meshes
      options.adaptiveMeshes ^= pressed(GLFW_KEY_M);
      options.freezeSelection ^= pressed(GLFW_KEY_F);
    }
    const bool shot = pressed(GLFW_KEY_P);
    // Look: arrows, or drag with the left button.
    const double turn = 1.2 * dt;
    yaw += (glfwGetKey(w, GLFW_KEY_LEFT) == GLFW_PRESS ? turn : 0) -
           (glfwGetKey(w, GLFW_KEY_RIGHT) == GLFW_PRESS ? turn : 0);
    pitch +=
        (glfwGetKey(w, GLFW_KEY_UP) == GLFW_PRESS ? turn : 0) - (glfwGetKey(w, GLFW_KEY_DOWN) == GLFW_PRESS ? turn : 0);
    double mx = 0, my = 0;
    glfwGetCursorPos(w, &mx, &my);
    if (glfwGetMouseButton(w, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS) {
      yaw -= (mx - lastX) * 0.004;
      pitch -= (my - lastY) * 0.004;
    }
    lastX = mx;
    lastY = my;
    pitch = std::clamp(pitch, -1.55, 1.55);
    const glm::dvec3 forward(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch));
    const glm::dvec3 right = glm::normalize(glm::cross(forward, glm::dvec3(0, 0, 1)));
    // Move: faster the higher above the terrain.
    double speed = std::max(20.0, 0.5 * (camera.position.z - minHeight));
    if (glfwGetKey(w, GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS) {
      speed *= 5;
    }
    auto key = [&](int k) { return glfwGetKey(w, k) == GLFW_PRESS ? 1.0 : 0.0; };
    camera.position += dt * speed *
                       ((key(GLFW_KEY_W) - key(GLFW_KEY_S)) * forward + (key(GLFW_KEY_D) - key(GLFW_KEY_A)) * right +
                        (key(GLFW_KEY_E) - key(GLFW_KEY_Q)) * glm::dvec3(0, 0, 1));
    camera.target = camera.position + forward;
    int fbw = 0, fbh = 0;
    glfwGetFramebufferSize(w, &fbw, &fbh);
    const bool last_frame = frames > 0 && frame + 1 >= frames;
    std::ostringstream text;
    text.precision(1);
    text << std::fixed << "parterra-view  " << fps << " fps";
    std::string preview, perRank;
    if (parallelRun) {
      // Every rank draws its share of this frame; rank 0 shows the composite.
      parallel::DrawToggles t;
      t.wireframe = options.wireframe;
      t.lodColours = options.lodColours;
      t.tileBounds = options.tileBounds;
      t.rankColours = rankColours;
      t.roi = showRoi;
      flight->setToggles(t);
      bool stopped = false;
      auto drawn = flight->renderFrame(flight->header(frame, camera), stopped);
      if (!drawn) {
        std::fprintf(stderr, "parterra-view: error: rank 0: %s\n", drawn.error().c_str());
        comm->abort(1);
      }
      presenter->present(drawn->image, fbw, fbh);
      const ParallelLines lines = parallelLines(*drawn, config);
      text << "  " << lines.text << "\nrank 0: " << frameLine(drawn->ranks.front().frame);
      perRank = trianglesPerRank(ranks, parallel::modeName(config.mode), config.balancer, lines.triangles);
      if (shot || last_frame) {
        image = std::move(drawn->image);
      }
    } else {
      const auto s = complete ? (*renderer)->renderComplete(camera, options, shot || last_frame ? &image : nullptr)
                              : (*renderer)->render(camera, options, shot || last_frame ? &image : nullptr);
      preview = previewLine(**renderer, width, height, showRoi, showCodec, *previewCodec);
      (*renderer)->blitTo(0, fbw, fbh);
      text << "  draw " << s.drawMs << " ms\n" << frameLine(s) << "\ntiles per level:";
      for (const int n : s.tilesPerLevel) {
        text << " " << n;
      }
      if (rankColours) {
        perRank = trianglesPerRank(previewRanks, modeName, balancerName, shareTriangles);
      }
    }
    const char* oneRank = parallelRun ? " (one rank only)" : "";
    text << "\n[1] wireframe " << (options.wireframe ? "on" : "off") << "  [2] LOD colours "
         << (options.lodColours ? "on" : "off") << "  [3] bounds " << (options.tileBounds ? "on" : "off")
         << "  [F] freeze " << (options.freezeSelection ? "on" : "off") << oneRank << "  [R] ROI "
         << (showRoi ? "on" : "off") << "  [C] codec " << (showCodec ? "on" : "off") << oneRank << "  [4] ranks "
         << (rankColours ? "on" : "off") << "  [M] meshes " << (options.adaptiveMeshes ? "adaptive" : "full") << oneRank
         << "  [P] screenshot" << preview;
    if (rankColours && !perRank.empty()) {
      text << "\n" << perRank;
    }
    overlay->draw(text.str(), fbw, fbh);
    glfwSwapBuffers(w);
    if (last_frame && !preview.empty()) {
      std::printf("%s\n", preview.substr(1).c_str()); // scripted runs see what the overlay showed
    }
    if (last_frame && !perRank.empty() && (rankColours || parallelRun)) {
      std::printf("%s\n", perRank.c_str());
    }
    // A tile that cannot be read is drawn from an ancestor or not at all: say which, once each.
    const std::vector<std::string> errors = cache.errors();
    for (; reported < errors.size(); ++reported) {
      std::fprintf(stderr, "parterra-view: warning: %s\n", errors[reported].c_str());
    }
    if (shot || last_frame) {
      if (auto r = terrain::gl::writePng(image, screenshot); !r) {
        std::fprintf(stderr, "parterra-view: error: %s\n", r.error().c_str());
        status = last_frame ? 1 : status; // a scripted run's screenshot is its output
      } else {
        std::printf("wrote %s\n", screenshot.c_str());
      }
    }
    if (++frame >= frames && frames > 0) {
      break;
    }
  }
  if (flight) {
    flight->stop(); // the other ranks' followFrames return
  }
  presenter.reset();
  overlay.reset();
  renderer->reset();
  return status;
}

} // namespace

int main(int argc, char** argv) {
  terrain::removePartialsOnSignal("parterra-view"); // a screenshot being written is removed on Ctrl-C
  // Under mpirun the ranks draw each frame together; without it the viewer
  // draws alone, as it always has.
  return parallel::mainUnderMpi(argc, argv, "parterra-view", run);
}
