// parterra-view's navigation driven by synthetic events over real frames
// (OSMesa) of real DEMs: a double-click lands on the ground point the depth
// buffer shows, a wheel step moves toward it and never below the ground,
// orbit and pan hold the point, a tap between frames is not lost, recorded
// keyframes replay to the same cameras, and the overlay fits 640x480.

#include <app/view/Ground.h>
#include <app/view/Navigator.h>
#include <app/view/Overlay.h>

#include <datatools/Tiler.h>
#include <terrain/CameraPath.h>
#include <terrain/TileCache.h>
#include <terrain/gl/OffscreenContext.h>
#include <terrain/gl/TerrainRenderer.h>

#include "TestSupport.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <fstream>
#include <memory>

using namespace parterra::test;
using namespace terrain;

namespace {

constexpr int kWidth = 320, kHeight = 256;

// One DEM tiled once for the suite, its renderer, and a frame of it.
struct Scene {
  fs::path dir;
  std::unique_ptr<TileStore> store;
  std::unique_ptr<TileCache> cache;
  std::unique_ptr<gl::OffscreenContext> context;
  std::unique_ptr<gl::TerrainRenderer> renderer;
  Camera camera;
  gl::Image frame;

  // The complete frame of `c` with its depth.
  void render(const Camera& c) {
    camera = c;
    gl::RenderOptions o;
    o.readDepth = true;
    renderer->renderComplete(c, o, &frame);
  }
  app::Picker picker() {
    return [this](double x, double y) { return app::pickFromDepth(camera, frame, x, y); };
  }
};

std::unique_ptr<Scene> makeScene(const std::string& name, const std::string& file, double spacing, double heightScale) {
  if (!fs::exists(dataDir() / file)) {
    return nullptr;
  }
  auto scene = std::make_unique<Scene>();
  scene->dir = fs::temp_directory_path() / ("parterra-navigator-" + name + "-" + std::to_string(::getpid()));
  datatools::TilerOptions options;
  options.memoryBytes = 4ull << 30;
  options.source.spacing = spacing;
  if (heightScale != 0) {
    options.source.heightScale = heightScale;
  }
  const fs::path store = scene->dir / "store";
  fs::create_directories(scene->dir);
  if (auto built = datatools::buildStore({(dataDir() / file).string()}, store.string(), options, {}); !built) {
    ADD_FAILURE() << built.error();
    return nullptr;
  }
  auto opened = TileStore::open(store.string());
  EXPECT_TRUE(opened.ok()) << opened.error();
  scene->store = std::make_unique<TileStore>(std::move(*opened));
  scene->cache = std::make_unique<TileCache>(*scene->store, CacheOptions{});
  auto context = gl::OffscreenContext::create(kWidth, kHeight);
  EXPECT_TRUE(context.ok()) << context.error();
  scene->context = std::move(*context);
  auto renderer = gl::TerrainRenderer::create(scene->context->gl(), *scene->store, *scene->cache, kWidth, kHeight);
  EXPECT_TRUE(renderer.ok()) << renderer.error();
  scene->renderer = std::move(*renderer);
  return scene;
}

class NavigatorTest : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    n49_ = makeScene("n49", "srtm/N49W123.tif", 0, 0).release();
    puget_ = makeScene("puget", "puget_sound/ps_height_1k.png", 160, 0.1).release();
  }
  static void TearDownTestSuite() {
    for (Scene* s : {n49_, puget_}) {
      if (s != nullptr) {
        const fs::path dir = s->dir;
        delete s;
        std::error_code ec;
        fs::remove_all(dir, ec);
      }
    }
  }
  void SetUp() override {
    if (n49_ == nullptr || puget_ == nullptr) {
      if (inCi()) {
        FAIL() << "real test data missing in CI (set PARTERRA_DATA)";
      }
      GTEST_SKIP() << "real test data missing";
    }
  }
  // A camera of the Turn path, where it looks over the terrain.
  static Camera turnCamera(const Scene& s, double t = 0.3) {
    return CameraPath::builtin("turn", s.store->manifest())->at(t, kWidth, kHeight);
  }
  static app::Navigator navigatorOver(app::Ground& ground, const Camera& start) {
    return app::Navigator(start, [&ground](const glm::dvec3& p) { return ground.clearance(p); }, {});
  }
  static inline Scene* n49_ = nullptr;
  static inline Scene* puget_ = nullptr;
};

app::InputEvent button(int code, int action, double x, double y, double time) {
  app::InputEvent e{app::InputEvent::Kind::Button, code, action};
  e.x = x;
  e.y = y;
  e.time = time;
  return e;
}

app::InputEvent move(double x, double y) {
  app::InputEvent e{app::InputEvent::Kind::Move};
  e.x = x;
  e.y = y;
  return e;
}

app::InputEvent wheel(double steps, double x, double y) {
  app::InputEvent e{app::InputEvent::Kind::Scroll};
  e.scroll = steps;
  e.x = x;
  e.y = y;
  return e;
}

app::InputEvent key(int code, int action) { return {app::InputEvent::Kind::Key, code, action}; }

double pitchDegreesOf(const Camera& c) {
  return std::asin(std::clamp(c.forward().z, -1.0, 1.0)) * 180 / 3.14159265358979;
}

// Metres a pixel spans at distance d (the tile error allowed at 1 px).
double metresPerPixel(const Camera& c, double d) { return 2 * d * std::tan(0.5 * c.fovY) / c.height; }

// Ground pixels of a frame, spread over it.
std::vector<std::array<int, 2>> groundPixels(const gl::Image& frame) {
  std::vector<std::array<int, 2>> out;
  for (const auto [x, y] : std::vector<std::array<int, 2>>{{160, 200}, {60, 170}, {270, 150}, {160, 140}, {30, 240}}) {
    if (frame.depth[std::size_t(y) * std::size_t(frame.width) + std::size_t(x)] > 0) {
      out.push_back({x, y});
    }
  }
  return out;
}

// The Turn camera's frame drawn, and the centre of a pixel of it that shows ground ({-1, -1}: none).
std::array<double, 2> groundPixelOfTurn(Scene& s) {
  s.render(CameraPath::builtin("turn", s.store->manifest())->at(0.3, kWidth, kHeight));
  const auto pixels = groundPixels(s.frame);
  return pixels.empty() ? std::array<double, 2>{-1, -1}
                        : std::array<double, 2>{pixels.front()[0] + 0.5, pixels.front()[1] + 0.5};
}

TEST_F(NavigatorTest, ADoubleClickFliesToTheGroundPointTheDepthBufferShows) {
  for (Scene* s : {n49_, puget_}) {
    app::Ground ground(*s->store);
    s->render(turnCamera(*s));
    const auto pixels = groundPixels(s->frame);
    ASSERT_GE(pixels.size(), 3u);
    for (const auto [x, y] : pixels) {
      SCOPED_TRACE(std::to_string(x) + "," + std::to_string(y));
      const auto point = app::pickFromDepth(s->camera, s->frame, x + 0.3, y + 0.7);
      ASSERT_TRUE(point.has_value());
      // The depth buffer's point is on the terrain, under that pixel.
      const double distance = glm::length(*point - s->camera.position);
      const auto above = ground.clearance(*point);
      ASSERT_TRUE(above.has_value());
      EXPECT_LE(std::abs(*above), std::max(1.0, 2 * metresPerPixel(s->camera, distance)));
      const auto back = app::projectToPixel(s->camera, *point);
      ASSERT_TRUE(back.has_value());
      EXPECT_NEAR(back->x, x + 0.5, 1e-3);
      EXPECT_NEAR(back->y, y + 0.5, 1e-3);
      // Two clicks: the flight ends looking at it from 0.35 of the way.
      app::Navigator nav = navigatorOver(ground, s->camera);
      nav.handle(button(GLFW_MOUSE_BUTTON_LEFT, GLFW_PRESS, x + 0.3, y + 0.7, 10.0), s->picker());
      nav.handle(button(GLFW_MOUSE_BUTTON_LEFT, GLFW_RELEASE, x + 0.3, y + 0.7, 10.1), s->picker());
      nav.handle(button(GLFW_MOUSE_BUTTON_LEFT, GLFW_PRESS, x + 0.3, y + 0.7, 10.2), s->picker());
      ASSERT_TRUE(nav.flying());
      app::KeyState keys;
      int frames = 0;
      for (; nav.flying() && frames < 100; ++frames) {
        nav.advance(1.0 / 30, keys);
      }
      EXPECT_NEAR(frames, 30, 1) << "a second's smooth flight";
      EXPECT_LE(glm::length(nav.camera().target - *point), 1e-9 * distance);
      const double left = glm::length(nav.camera().position - *point);
      EXPECT_NEAR(left, 0.35 * distance, 1e-6 * distance);
      EXPECT_GE(ground.clearance(nav.camera().position).value_or(1e9), 5 - 1e-6);
    }
  }
}

TEST_F(NavigatorTest, AWheelStepMovesTowardThePointUnderTheCursorAndNeverBelowTheGround) {
  for (Scene* s : {n49_, puget_}) {
    app::Ground ground(*s->store);
    const auto [x, y] = groundPixelOfTurn(*s);
    ASSERT_GT(x, 0) << "no ground in the frame";
    app::Navigator nav = navigatorOver(ground, s->camera);
    const auto start = app::pickFromDepth(s->camera, s->frame, x, y);
    ASSERT_TRUE(start.has_value());
    // One step in: 0.8 of the distance, the point still under the cursor.
    const double d0 = glm::length(*start - nav.camera().position);
    nav.handle(wheel(1, x, y), s->picker());
    EXPECT_NEAR(glm::length(*start - nav.camera().position), 0.8 * d0, 1e-6 * d0);
    const auto under = app::projectToPixel(nav.camera(), *start);
    ASSERT_TRUE(under.has_value());
    EXPECT_NEAR(under->x, x, 1e-3);
    EXPECT_NEAR(under->y, y, 1e-3);
    // Forty steps in, each toward what the new frame shows there: closer
    // every time, and the eye stays above the ground, at least 5 m up.
    double last = 0.8 * d0;
    for (int step = 0; step < 40; ++step) {
      s->render(nav.camera());
      const auto point = app::pickFromDepth(s->camera, s->frame, x, y);
      ASSERT_TRUE(point.has_value()) << "step " << step;
      nav.handle(wheel(1, x, y), s->picker());
      const double now = glm::length(*point - nav.camera().position);
      EXPECT_LE(now, glm::length(*point - s->camera.position) + 1e-9) << "step " << step;
      const auto above = ground.clearance(nav.camera().position);
      ASSERT_TRUE(above.has_value());
      EXPECT_GE(*above, 5 - 1e-6) << "step " << step;
      last = now;
    }
    const double above = ground.clearance(nav.camera().position).value_or(1e9);
    EXPECT_LE(above, 10.0) << "forty steps bring the eye down to the limit (" << last << " m from the point)";
    // Three steps out: 1.25^3 as far.
    s->render(nav.camera());
    const auto point = app::pickFromDepth(s->camera, s->frame, x, y);
    ASSERT_TRUE(point.has_value());
    const double before = glm::length(*point - nav.camera().position);
    nav.handle(wheel(-3, x, y), s->picker());
    EXPECT_NEAR(glm::length(*point - nav.camera().position), before / (0.8 * 0.8 * 0.8), 1e-6 * before);
  }
}

TEST_F(NavigatorTest, OrbitKeepsThePivotUnderItsPixelAndPanKeepsTheGroundPointUnderTheCursor) {
  for (Scene* s : {n49_, puget_}) {
    app::Ground ground(*s->store);
    const auto [x, y] = groundPixelOfTurn(*s);
    ASSERT_GT(x, 0) << "no ground in the frame";
    const auto pivot = app::pickFromDepth(s->camera, s->frame, x, y);
    ASSERT_TRUE(pivot.has_value());
    app::Navigator nav = navigatorOver(ground, s->camera);
    const double d = glm::length(*pivot - nav.camera().position);
    nav.handle(button(GLFW_MOUSE_BUTTON_LEFT, GLFW_PRESS, x, y, 0), s->picker());
    nav.handle(move(x + 40, y), s->picker());
    nav.handle(move(x + 40, y - 10), s->picker());
    nav.handle(button(GLFW_MOUSE_BUTTON_LEFT, GLFW_RELEASE, x + 40, y - 10, 0.5), s->picker());
    EXPECT_GT(glm::length(nav.camera().position - s->camera.position), 0.05 * d) << "the orbit moved the eye";
    EXPECT_NEAR(glm::length(*pivot - nav.camera().position), d, 1e-6 * d);
    auto at = app::projectToPixel(nav.camera(), *pivot);
    ASSERT_TRUE(at.has_value());
    EXPECT_NEAR(at->x, x, 1e-3);
    EXPECT_NEAR(at->y, y, 1e-3);
    // Pan: the ground point under the press follows the cursor.
    s->render(nav.camera());
    const auto held = app::pickFromDepth(s->camera, s->frame, x, y);
    ASSERT_TRUE(held.has_value());
    nav.handle(button(GLFW_MOUSE_BUTTON_RIGHT, GLFW_PRESS, x, y, 1), s->picker());
    nav.handle(move(x - 30, y + 12), s->picker());
    nav.handle(button(GLFW_MOUSE_BUTTON_RIGHT, GLFW_RELEASE, x - 30, y + 12, 1.5), s->picker());
    at = app::projectToPixel(nav.camera(), *held);
    ASSERT_TRUE(at.has_value());
    EXPECT_NEAR(at->x, x - 30, 0.05);
    EXPECT_NEAR(at->y, y + 12, 0.05);
    // Home flies back to the start.
    nav.handle(key(GLFW_KEY_HOME, GLFW_PRESS), s->picker());
    for (int f = 0; f < 40; ++f) {
      nav.advance(1.0 / 30, app::KeyState{});
    }
    EXPECT_FALSE(nav.flying());
    EXPECT_EQ(nav.camera().position, turnCamera(*s).position);
    EXPECT_EQ(nav.camera().target, turnCamera(*s).target);
  }
}

TEST_F(NavigatorTest, ACameraPastALimitStillTurnsAndAFlightNeverDipsBelowTheGround) {
  Scene& s = *n49_;
  app::Ground ground(*s.store);
  // A pivot seen at a low angle (0.01 rad, under the orbit's 0.02 limit):
  // the orbit still turns around it, holding its distance.
  Camera level;
  level.position = {0, 0, 1000};
  level.target = {0, 10000, 900};
  level.width = kWidth;
  level.height = kHeight;
  const glm::dvec3 pivot(0, 10000, 900);
  app::Navigator nav(level, {}, {});
  const auto there = [&](double, double) { return std::optional<glm::dvec3>(pivot); };
  nav.handle(button(GLFW_MOUSE_BUTTON_LEFT, GLFW_PRESS, 160, 128, 0), there);
  nav.handle(move(200, 128), there);
  EXPECT_GT(glm::length(nav.camera().position - level.position), 100.0) << "the orbit turned";
  EXPECT_NEAR(glm::length(nav.camera().position - pivot), glm::length(level.position - pivot), 1e-6);
  // Straight down (a keyframe file may say so): the arrows turn it up.
  Camera down = turnCamera(s);
  down.target = down.position - glm::dvec3(0, 0, 3000);
  app::Navigator looking = navigatorOver(ground, down);
  app::KeyState keys;
  keys.apply(key(GLFW_KEY_UP, GLFW_PRESS));
  EXPECT_TRUE(looking.advance(0.2, keys));
  EXPECT_GT(pitchDegreesOf(looking.camera()), -89.9) << "turned up from straight down";
  // Home on the far side of a ridge, both cameras 50 m up: the straight
  // line between them runs through the ridge; every frame of the flight
  // stays above it.
  const auto ridge = [](const glm::dvec3& p) {
    return std::optional<double>(p.z - (p.y > 4000 && p.y < 6000 ? 500.0 : 0.0));
  };
  Camera home = level, away = level;
  home.position = {0, 10000, 50};
  home.target = {0, 11000, 40};
  away.position = {0, 0, 50};
  away.target = {0, 1000, 40};
  app::Navigator flier(home, ridge, {});
  flier.setCamera(away);
  flier.flyHome();
  for (int f = 0; f < 40 && flier.flying(); ++f) {
    flier.advance(1.0 / 30, app::KeyState{});
    EXPECT_GE(*ridge(flier.camera().position), 5 - 1e-6) << "frame " << f << " of the flight home";
  }
  EXPECT_EQ(flier.camera().position, home.position);
}

TEST_F(NavigatorTest, AMarchThatMissesTheStoreEndsAtItsBox) {
  Scene& s = *puget_;
  app::Ground ground(*s.store);
  const auto& b = s.store->manifest().metricBounds;
  const glm::dvec3 outside(b[3] + 5000, b[4] + 5000, b[5] + 100);
  // Away from the store, and level above it: none, without marching 10^7 m.
  EXPECT_FALSE(ground.march(outside, glm::normalize(glm::dvec3(1, 1, 0)), 1e7).has_value());
  EXPECT_FALSE(ground.march(outside, glm::dvec3(0, 0, 1), 1e7).has_value());
  // Toward its centre and down: it meets the ground.
  const glm::dvec3 centre(0.5 * (b[0] + b[3]), 0.5 * (b[1] + b[4]), b[2]);
  const auto hit = ground.march(outside, glm::normalize(centre - outside), 1e7);
  ASSERT_TRUE(hit.has_value());
  EXPECT_LE(std::abs(ground.clearance(*hit).value_or(1e9)), 0.05);
}

TEST_F(NavigatorTest, AKeyTappedBetweenTwoFramesStillMovesAndToggles) {
  Scene& s = *n49_;
  app::Ground ground(*s.store);
  app::Navigator nav = navigatorOver(ground, turnCamera(s));
  app::KeyState keys;
  // W pressed and released before the frame: held for that frame, moved forward.
  for (const auto& e : {key(GLFW_KEY_W, GLFW_PRESS), key(GLFW_KEY_W, GLFW_RELEASE), key(GLFW_KEY_2, GLFW_PRESS),
                        key(GLFW_KEY_2, GLFW_RELEASE)}) {
    keys.apply(e);
  }
  EXPECT_FALSE(keys.down(GLFW_KEY_W));
  EXPECT_TRUE(keys.held(GLFW_KEY_W));
  EXPECT_EQ(keys.presses(GLFW_KEY_2), 1);
  const glm::dvec3 before = nav.camera().position;
  EXPECT_TRUE(nav.advance(0.1, keys));
  EXPECT_GT(glm::dot(nav.camera().position - before, turnCamera(s).forward()), 1.0);
  keys.endFrame();
  EXPECT_EQ(keys.presses(GLFW_KEY_2), 0);
  const glm::dvec3 after = nav.camera().position;
  EXPECT_FALSE(nav.advance(0.1, keys)) << "the tap moves one frame only";
  EXPECT_EQ(nav.camera().position, after);
  // Held down across frames, it keeps moving; repeats are not presses.
  keys.apply(key(GLFW_KEY_S, GLFW_PRESS));
  keys.endFrame();
  keys.apply(key(GLFW_KEY_S, GLFW_REPEAT));
  EXPECT_EQ(keys.presses(GLFW_KEY_S), 0);
  EXPECT_TRUE(nav.advance(0.1, keys));
}

// A flight with the keys and the wheel, a keyframe at each of its stops,
// recorded into the scene's folder as parterra-view's K writes it.
std::vector<Camera> recordFlight(Scene& s, const fs::path& file) {
  app::Ground ground(*s.store);
  app::Navigator nav(CameraPath::builtin("turn", s.store->manifest())->at(0.1, kWidth, kHeight),
                     [&ground](const glm::dvec3& p) { return ground.clearance(p); }, {});
  std::vector<Camera> recorded{nav.camera()};
  for (int stop = 0; stop < 4; ++stop) {
    app::KeyState keys;
    keys.apply(key(stop % 2 == 0 ? GLFW_KEY_W : GLFW_KEY_D, GLFW_PRESS));
    keys.apply(key(GLFW_KEY_LEFT, GLFW_PRESS));
    for (int f = 0; f < 10; ++f) {
      nav.advance(0.05, keys);
    }
    nav.handle(wheel(stop % 2 == 0 ? 1 : -1, 100, 200), [](double, double) { return std::nullopt; });
    recorded.push_back(nav.camera());
  }
  std::ofstream(file) << ground.keyframeFile(recorded, "test flight");
  return recorded;
}

TEST_F(NavigatorTest, RecordedKeyframesReplayToTheSameCamerasWithinOneInAMillion) {
  for (Scene* s : {n49_, puget_}) {
    const fs::path file = s->dir / "recorded.toml";
    const std::vector<Camera> recorded = recordFlight(*s, file);
    const std::string form = s == n49_ ? "lon = " : "col = ";
    std::ifstream in(file);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find(form), std::string::npos) << text;
    auto path = CameraPath::fromFile(file.string(), s->store->manifest(),
                                     [&](double c, double r) { return s->store->heightAt(c, r); });
    ASSERT_TRUE(path.ok()) << path.error();
    EXPECT_TRUE(path->warnings().empty());
    for (std::size_t k = 0; k < recorded.size(); ++k) {
      const Camera replayed = path->at(double(k) / double(recorded.size() - 1), kWidth, kHeight);
      const double scale = std::max(glm::length(recorded[k].position), glm::length(recorded[k].target));
      EXPECT_LE(glm::length(replayed.position - recorded[k].position), 1e-6 * scale) << "keyframe " << k;
      EXPECT_LE(glm::length(replayed.target - recorded[k].target), 1e-6 * scale) << "keyframe " << k;
    }
  }
}

// (Named Parallel...: the sanitizer pass runs it without leak checks, as
// every test under mpirun.)
TEST_F(NavigatorTest, ParallelRunsAndOneRankFlyARecordedPath) {
  for (Scene* s : {n49_, puget_}) {
    const fs::path file = s->dir / "flown.toml";
    recordFlight(*s, file);
    for (const int ranks : {1, 3}) {
      const fs::path out = s->dir / ("frames-" + std::to_string(ranks));
      const std::string render = std::string(PARTERRA_RENDER_EXE) + " " + quote(s->store->path()) + " --path " +
                                 quote(file.string()) + " --frames 5 --size 96x64 --mode " +
                                 (ranks == 1 ? "single" : "sort-last") + " -o " + quote(out.string());
      const auto r = runCommand(ranks == 1 ? render : mpirun(ranks) + render);
      EXPECT_EQ(r.exitCode, 0) << r.output;
      EXPECT_TRUE(fs::exists(out / "frame-0004.png")) << r.output;
    }
  }
}

TEST_F(NavigatorTest, TheStoresHeightsFindTheGroundTheDepthBufferShows) {
  // Where a composited frame has no depth (sort-first), picks march the store's heights.
  for (Scene* s : {n49_, puget_}) {
    app::Ground ground(*s->store);
    s->render(turnCamera(*s));
    for (const auto [x, y] : groundPixels(s->frame)) {
      if (y < 170) {
        continue; // near the horizon a ray grazes ridges the drawn mesh rounds off
      }
      const auto depth = app::pickFromDepth(s->camera, s->frame, x + 0.5, y + 0.5);
      ASSERT_TRUE(depth.has_value());
      const double d = glm::length(*depth - s->camera.position);
      const auto marched = ground.march(s->camera.position, app::rayThrough(s->camera, x + 0.5, y + 0.5), 1e6);
      ASSERT_TRUE(marched.has_value()) << x << "," << y;
      // Both are the surface along one ray; they differ by the drawn mesh's error.
      EXPECT_LE(glm::length(*marched - *depth), 0.05 * d) << x << "," << y << " at " << d << " m";
      EXPECT_LE(std::abs(ground.clearance(*marched).value_or(1e9)), 0.05);
    }
    EXPECT_FALSE(ground.march(s->camera.position, glm::dvec3(0, 0, 1), 1e5).has_value()) << "straight up: sky";
  }
}

TEST(OverlayLayout, At640x480EveryLineFitsTheWindow) {
  app::OverlayContent content;
  content.text = "parterra-view  11.2 fps  draw 84.1 ms\n523846 triangles, max error 5.7 px, 228 pending, RAM 12.0 "
                 "MiB, GPU 16.1 MiB\ntiles per level: 0 0 0 0 0 66 0\ncamera 49.15027 N, 123.30088 W, 2859 m above "
                 "the datum, 2859 m above the ground; heading 0, pitch -3\ncursor 49.42774 N, 123.28181 W, ground "
                 "-0.0 m\nleft drag orbit, right drag pan, wheel zoom, double-click fly to, Home start; W/S A/D Q/E "
                 "move, arrows turn, Shift faster\n[1] wireframe off  [2] LOD colours off  [3] bounds off  [F] freeze "
                 "off  [R] ROI off  [C] codec off  [4] ranks on  [M] meshes adaptive  [K] keyframe  [P] screenshot "
                 "a-word-far-wider-than-any-window-can-hold-" +
                 std::string(80, 'x');
  content.headingDegrees = 135;
  content.metresPerPixel = 37.5;
  content.legendTitle = "levels";
  for (int l = 0; l < 12; ++l) {
    content.legend.push_back({std::to_string(l), terrain::gl::kLevelColours[std::size_t(l) % 8]});
  }
  for (const auto [w, h] : std::vector<std::array<int, 2>>{{640, 480}, {800, 600}, {1280, 1024}}) {
    const app::OverlayLayout layout = app::layoutOverlay(content, w, h);
    ASSERT_GT(layout.textBoxes.size(), 20u);
    for (const ScreenRect& r : layout.textBoxes) {
      EXPECT_GE(r.x0, 0);
      EXPECT_GE(r.y0, 0);
      EXPECT_LE(r.x1, w) << w << "x" << h;
      EXPECT_LE(r.y1, h) << w << "x" << h;
    }
    for (const app::OverlayShape& shape : layout.shapes) {
      for (std::size_t i = 0; i < shape.triangles.size(); i += 2) {
        EXPECT_GE(shape.triangles[i], -0.5f);
        EXPECT_LE(shape.triangles[i], float(w) + 0.5f);
        EXPECT_GE(shape.triangles[i + 1], -0.5f);
        EXPECT_LE(shape.triangles[i + 1], float(h) + 0.5f);
      }
    }
  }
  // Non-ASCII text (a path's UTF-8, a tab) is drawn as '?', and a short
  // window leaves lines out rather than draw them over the bottom.
  content.text += "\nrecorded in /home/user/T\xc3\xa9"
                  "l\xc3\xa9"
                  "chargements/keys.toml\t(3 keyframes)";
  for (const int h : {120, 200, 480}) {
    const app::OverlayLayout layout = app::layoutOverlay(content, 640, h);
    for (const ScreenRect& r : layout.textBoxes) {
      EXPECT_LE(r.y1, h) << "640x" << h;
      EXPECT_GE(r.y0, 0) << "640x" << h;
    }
  }
  // Wrapping loses no word.
  const auto lines = app::wrapText(content.text, 624, app::overlayTextScale(640));
  std::string joined;
  for (const std::string& l : lines) {
    joined += l;
  }
  for (const char* word : {"Shift", "screenshot", "datum,", "-0.0"}) {
    EXPECT_NE(joined.find(word), std::string::npos) << word;
  }
}

} // namespace
