// parterra-view: fly over a tile store in a window (GLFW), with a statistics
// overlay. Keys: W/S forward/back, A/D sideways, Q/E down/up, arrows or
// mouse drag to look, Shift faster; 1 wireframe, 2 LOD colours, 3 tile
// bounds, 4 rank colours (the share each of N ranks would draw under a
// balancer that needs no history: static or lod-aware), M full grids
// instead of adaptive meshes, F freeze the selection, R what region-of-interest read-back and
// C what the image codec (--codec) would do with this frame on a rank of a
// parallel run, P screenshot, Esc quit.

#include <parallel/Codec.h>
#include <parallel/PixelRegion.h>
#include <parallel/Roi.h>

#include <loadbalance/Balancer.h>
#include <loadbalance/RenderingSet.h>
#include <terrain/CameraPath.h>
#include <terrain/Process.h>
#include <terrain/TileCache.h>
#include <terrain/TileStore.h>
#include <terrain/gl/ImageFile.h>
#include <terrain/gl/TerrainRenderer.h>

#include <CLI/CLI.hpp>
#define GLFW_INCLUDE_NONE // GL comes from our entry-point table
#include <GLFW/glfw3.h>
#include <stb_easy_font.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace {

int failWith(const std::string& message) {
  std::fprintf(stderr, "parterra-view: error: %s\n", message.c_str());
  return 1;
}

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

} // namespace

int main(int argc, char** argv) {
  terrain::removePartialsOnSignal("parterra-view"); // a screenshot being written is removed on Ctrl-C
  CLI::App app{"parterra-view: fly over a tile store in a window. Keys: W/S A/D Q/E move, arrows or mouse drag look, "
               "Shift faster, 1 wireframe, 2 LOD colours, 3 tile bounds, 4 rank colours, M full grids (not adaptive "
               "meshes), F freeze selection, R ROI, C codec, P screenshot, Esc quit."};
  std::string storePath, screenshot = "parterra-view.png", toggles;
  int width = 1280, height = 1024, frames = 0;
  double threshold = 1.0;
  app.add_option("store", storePath, "Tile store directory")->required();
  app.add_option("--width", width, "Window width, pixels")->check(CLI::Range(16, 16384))->capture_default_str();
  app.add_option("--height", height, "Window height, pixels")->check(CLI::Range(16, 16384))->capture_default_str();
  app.add_option("--threshold", threshold, "Screen-space error threshold, pixels (0: full resolution)")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  std::string primeBudget = "8M";
  app.add_option("--prime-budget", primeBudget,
                 "Coarsest whole levels read and kept on the GPU before the first frame, so no frame is empty (0: "
                 "none)")
      ->capture_default_str();
  app.add_option("--screenshot", screenshot, "Where P (and --frames) writes the frame")->capture_default_str();
  app.add_option("--frames", frames,
                 "Quit after N frames, writing a screenshot (scripted runs, tests); 0: until the window closes")
      ->check(CLI::Range(0, 100000000))
      ->capture_default_str();
  app.add_option("--toggle", toggles,
                 "Toggles to start with: any of wireframe,lod,bounds,ranks,full,freeze,roi,codec (comma-separated)");
  int ranks = 4;
  std::string balanceMode = "sort-last", balancerName = "lod-aware";
  app.add_option("--ranks", ranks, "Rank colours ([4], --toggle ranks): ranks that share the frame (1..8)")
      ->check(CLI::Range(1, 8))
      ->capture_default_str();
  app.add_option("--balance-mode", balanceMode, "Rank colours: sort-last (ranges) or sort-first (strips)")
      ->check(CLI::IsMember({"sort-last", "sort-first"}))
      ->capture_default_str();
  app.add_option("--balancer", balancerName,
                 "Rank colours: static or lod-aware (time-based and cache-aware need a parallel run's times: "
                 "parterra-render --rank-colours)")
      ->check(CLI::IsMember({"static", "lod-aware"}))
      ->capture_default_str();
  std::string codecName = "lz4";
  app.add_option("--codec", codecName, "Image codec the C overlay measures on the frame (as parterra-render --codec)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (!std::isfinite(threshold)) { // CLI::Range lets NaN through
    return failWith("--threshold: expected a number of pixels in 0..1000, got " + std::to_string(threshold));
  }
  const auto codec = parallel::codecByName(codecName);
  if (!codec || codecName == "auto") {
    return failWith("--codec: " +
                    (codec ? std::string("auto picks per frame in parallel runs; name one codec") : codec.error()));
  }

  auto store = terrain::TileStore::open(storePath);
  if (!store) {
    return failWith(store.error());
  }
  if (glfwInit() == 0) {
    return failWith("GLFW cannot start (no display? try xvfb-run -a)");
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  GLFWwindow* window = glfwCreateWindow(width, height, "parterra-view", nullptr, nullptr);
  if (window == nullptr) {
    glfwTerminate();
    return failWith("GLFW cannot open an OpenGL 4.5 core window");
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(0);
  auto gl = terrain::gl::Functions::load(lookup);
  if (!gl) {
    return failWith(gl.error());
  }
  terrain::TileCache cache(*store, {});
  auto renderer = terrain::gl::TerrainRenderer::create(*gl, *store, cache, width, height);
  if (!renderer) {
    return failWith(renderer.error());
  }
  auto overlayProgram = terrain::gl::buildProgram(*gl, Overlay::kVertexShader, Overlay::kFragmentShader);
  if (!overlayProgram) {
    return failWith("overlay: " + overlayProgram.error());
  }
  Overlay overlay(*gl, *overlayProgram);

  terrain::gl::RenderOptions options;
  options.selection.pixelThreshold = threshold;
  bool showRoi = false, showCodec = false, rankColours = false;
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
      options.adaptiveMeshes = false;
    } else if (name == "freeze") {
      options.freezeSelection = true;
    } else if (name == "roi") {
      showRoi = true;
    } else if (name == "codec") {
      showCodec = true;
    } else if (!name.empty()) {
      return failWith("--toggle: unknown '" + name +
                      "' (expected wireframe, lod, bounds, ranks, full, freeze, roi, codec)");
    }
  }
  const auto primeBytes = terrain::parseBytes(primeBudget);
  if (!primeBytes) {
    return failWith("--prime-budget: expected a byte size such as 8M (K, M, G, T: powers of 1024; 0: none), got '" +
                    primeBudget + "'");
  }
  if (const auto primed = (*renderer)->prime(*primeBytes, options); primed.tiles > 0) {
    std::fprintf(stderr,
                 "parterra-view: before the first frame: levels 0-%d (%d tiles, %.1f MiB) on the GPU in %.0f ms\n",
                 primed.levels - 1, primed.tiles, double(primed.bytes) / 1048576.0, primed.ms);
  }
  // Rank colours: the shares `ranks` ranks would draw this frame.
  auto balancer = loadbalance::makeBalancer(balancerName);
  if (!balancer) {
    return failWith("--balancer: " + balancer.error());
  }
  std::vector<double> shareTriangles;
  options.tints = [&](const std::vector<terrain::RenderTile>& tiles) {
    terrain::gl::RenderOptions::Tints tints;
    shareTriangles.assign(std::size_t(ranks), 0.0);
    if (!rankColours) {
      return tints;
    }
    const bool strips = balanceMode == "sort-first";
    const loadbalance::Frame f = loadbalance::frameOf(tiles, strips, width, height);
    const std::vector<int> bounds = (*balancer)->split(f, ranks);
    shareTriangles = loadbalance::drawnTriangles(f, bounds);
    if (strips) {
      tints.strips = bounds;
    } else {
      for (int k = 0; k < ranks; ++k) {
        tints.perTile.resize(std::size_t(bounds[std::size_t(k) + 1]), k);
      }
    }
    return tints;
  };
  // Start where the Turn path starts.
  const auto path = terrain::CameraPath::builtin("turn", store->manifest());
  terrain::Camera camera = path->at(0.0, width, height);
  const glm::dvec3 look = camera.forward();
  double yaw = std::atan2(look.y, look.x), pitch = std::asin(std::clamp(look.z, -1.0, 1.0));
  const auto& levels = store->manifest().levelStats;
  const double minHeight = levels.empty() ? 0.0 : levels.back().minHeight;

  bool previous[GLFW_KEY_LAST + 1] = {};
  auto pressed = [&](int key) { // edge-triggered
    const bool down = glfwGetKey(window, key) == GLFW_PRESS;
    const bool edge = down && !previous[key];
    previous[key] = down;
    return edge;
  };
  double lastX = 0, lastY = 0;
  glfwGetCursorPos(window, &lastX, &lastY);
  auto last = std::chrono::steady_clock::now();
  std::size_t reported = 0; // the pool's read errors said so far
  int status = 0;
  terrain::gl::Image image;
  int frame = 0;
  double fps = 0;
  while (glfwWindowShouldClose(window) == 0) {
    glfwPollEvents();
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::min(0.25, std::chrono::duration<double>(now - last).count());
    last = now;
    fps = 0.9 * fps + 0.1 * (dt > 0 ? 1.0 / dt : 0.0);
    if (glfwGetKey(window, GLFW_KEY_ESCAPE) == GLFW_PRESS) {
      break;
    }
    options.wireframe ^= pressed(GLFW_KEY_1);
    options.lodColours ^= pressed(GLFW_KEY_2);
    options.tileBounds ^= pressed(GLFW_KEY_3);
    rankColours ^= pressed(GLFW_KEY_4);
    options.adaptiveMeshes ^= pressed(GLFW_KEY_M);
    options.freezeSelection ^= pressed(GLFW_KEY_F);
    showRoi ^= pressed(GLFW_KEY_R);
    showCodec ^= pressed(GLFW_KEY_C);
    const bool shot = pressed(GLFW_KEY_P);
    // Look: arrows, or drag with the left button.
    const double turn = 1.2 * dt;
    yaw += (glfwGetKey(window, GLFW_KEY_LEFT) == GLFW_PRESS ? turn : 0) -
           (glfwGetKey(window, GLFW_KEY_RIGHT) == GLFW_PRESS ? turn : 0);
    pitch += (glfwGetKey(window, GLFW_KEY_UP) == GLFW_PRESS ? turn : 0) -
             (glfwGetKey(window, GLFW_KEY_DOWN) == GLFW_PRESS ? turn : 0);
    double mx = 0, my = 0;
    glfwGetCursorPos(window, &mx, &my);
    if (glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS) {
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
    if (glfwGetKey(window, GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS) {
      speed *= 5;
    }
    auto key = [&](int k) { return glfwGetKey(window, k) == GLFW_PRESS ? 1.0 : 0.0; };
    camera.position += dt * speed *
                       ((key(GLFW_KEY_W) - key(GLFW_KEY_S)) * forward + (key(GLFW_KEY_D) - key(GLFW_KEY_A)) * right +
                        (key(GLFW_KEY_E) - key(GLFW_KEY_Q)) * glm::dvec3(0, 0, 1));
    camera.target = camera.position + forward;
    int fbw = 0, fbh = 0;
    glfwGetFramebufferSize(window, &fbw, &fbh);
    const bool last_frame = frames > 0 && frame + 1 >= frames;
    const auto s = (*renderer)->render(camera, options, shot || last_frame ? &image : nullptr);
    const std::string preview = previewLine(**renderer, width, height, showRoi, showCodec, *codec);
    (*renderer)->blitTo(0, fbw, fbh);
    std::ostringstream text;
    text.precision(1);
    text << std::fixed << "parterra-view  " << fps << " fps  draw " << s.drawMs << " ms\n"
         << s.triangles << " triangles, max error " << s.maxScreenError << " px, " << s.fetchPending << " pending, RAM "
         << double(s.ramBytes) / 1048576.0 << " MiB, GPU " << double(s.gpuBytes) / 1048576.0 << " MiB\n"
         << "tiles per level:";
    for (const int n : s.tilesPerLevel) {
      text << " " << n;
    }
    text << "\n[1] wireframe " << (options.wireframe ? "on" : "off") << "  [2] LOD colours "
         << (options.lodColours ? "on" : "off") << "  [3] bounds " << (options.tileBounds ? "on" : "off")
         << "  [F] freeze " << (options.freezeSelection ? "on" : "off") << "  [R] ROI " << (showRoi ? "on" : "off")
         << "  [C] codec " << (showCodec ? "on" : "off") << "  [4] ranks " << (rankColours ? "on" : "off")
         << "  [M] meshes " << (options.adaptiveMeshes ? "adaptive" : "full") << "  [P] screenshot" << preview;
    if (rankColours) {
      text << "\n" << ranks << " ranks, " << balanceMode << ", " << balancerName << ": triangles per rank";
      for (const double t : shareTriangles) {
        text << " " << std::int64_t(t);
      }
    }
    overlay.draw(text.str(), fbw, fbh);
    glfwSwapBuffers(window);
    if (last_frame && !preview.empty()) {
      std::printf("%s\n", preview.substr(1).c_str()); // scripted runs see what the overlay showed
    }
    if (last_frame && rankColours) {
      std::printf("%d ranks, %s, %s: triangles per rank", ranks, balanceMode.c_str(), balancerName.c_str());
      for (const double t : shareTriangles) {
        std::printf(" %lld", static_cast<long long>(t));
      }
      std::printf("\n");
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
  renderer->reset();
  glfwDestroyWindow(window);
  glfwTerminate();
  return status;
}
