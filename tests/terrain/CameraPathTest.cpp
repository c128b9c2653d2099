#include <datatools/Tiler.h>
#include <terrain/CameraPath.h>
#include <terrain/GeoFrame.h>
#include <terrain/TileStore.h>

#include "TestSupport.h"

#include <fstream>
#include <unistd.h>

using namespace parterra::test;
using namespace terrain;

namespace {

Manifest store() {
  Manifest m;
  m.metricBounds = {-50000, -40000, -100, 50000, 40000, 3000};
  LevelStats leaf;
  leaf.minHeight = 0;
  leaf.maxHeight = 2000;
  m.levelStats = {leaf};
  return m;
}

} // namespace

TEST(CameraPath, BuiltinPathsFitTheStoreAndMoveSmoothly) {
  for (const auto& name : CameraPath::builtinNames()) {
    auto path = CameraPath::builtin(name, store());
    ASSERT_TRUE(path.ok()) << path.error();
    glm::dvec3 previous = path->at(0.0, 1280, 1024).position;
    double longest = 0, total = 0;
    for (int i = 1; i <= 400; ++i) {
      const Camera c = path->at(i / 400.0, 1280, 1024);
      EXPECT_GT(c.position.z, 0.0) << name << ": above the lowest ground";
      EXPECT_GT(c.position.x, -50000 * 1.2) << name;
      EXPECT_LT(c.position.x, 50000 * 1.2) << name;
      EXPECT_GT(glm::length(c.target - c.position), 1.0) << name;
      const double step = glm::length(c.position - previous);
      longest = std::max(longest, step);
      total += step;
      previous = c.position;
    }
    EXPECT_GT(total, 1000.0) << name << " should go somewhere";
    EXPECT_LT(longest, 6.0 * total / 400) << name << ": no jumps between keyframes";
  }
  EXPECT_FALSE(CameraPath::builtin("loop-the-loop", store()).ok());
}

TEST(CameraPath, TurnKeepsTheHorizonInViewAndZoomDescends) {
  auto turn = CameraPath::builtin("turn", store());
  ASSERT_TRUE(turn.ok());
  for (double t : {0.0, 0.5, 1.0}) {
    const Camera c = turn->at(t, 1280, 1024);
    EXPECT_LT(std::abs(c.forward().z), std::sin(0.5 * c.fovY))
        << "looking down less than half the fov: horizon visible";
  }
  auto zoom = CameraPath::builtin("zoom", store());
  ASSERT_TRUE(zoom.ok());
  EXPECT_GT(zoom->at(0.0, 1280, 1024).position.z, 4 * zoom->at(1.0, 1280, 1024).position.z);
}

TEST(CameraPath, ReadsKeyframeFilesAndNamesWhatIsWrong) {
  ScratchDir dir;
  std::ofstream(dir / "ok.toml") << "name = \"x\"\n[[keyframe]]\neye = { u = 0.0, v = 0.0, h = 1.0, m = 10 }\n"
                                    "target = { u = 1.0, v = 1.0 }\n[[keyframe]]\neye = { u = 1.0, v = 0.0, h = 1.0 }\n"
                                    "target = { u = 0.5 }\n";
  auto ok = CameraPath::load(dir / "ok.toml", store());
  ASSERT_TRUE(ok.ok()) << ok.error();
  EXPECT_NEAR(ok->at(0.0, 100, 100).position.x, -50000, 1e-6);
  EXPECT_NEAR(ok->at(0.0, 100, 100).position.z, 2010, 1e-6);
  EXPECT_NEAR(ok->at(1.0, 100, 100).position.x, 50000, 1e-6);
  std::ofstream(dir / "typo.toml") << "[[keyframe]]\neye = { u = 0.1, w = 3 }\ntarget = { }\n";
  auto typo = CameraPath::load(dir / "typo.toml", store());
  ASSERT_FALSE(typo.ok());
  EXPECT_NE(typo.error().find("typo.toml: keyframe 1: eye.w"), std::string::npos) << typo.error();
  std::ofstream(dir / "broken.toml") << "[[keyframe]\n";
  auto broken = CameraPath::load(dir / "broken.toml", store());
  ASSERT_FALSE(broken.ok());
  EXPECT_NE(broken.error().find("broken.toml:1"), std::string::npos) << broken.error();
  std::ofstream(dir / "extra.toml") << "speed = 3\n[[keyframe]]\neye = {}\ntarget = {}\n";
  EXPECT_FALSE(CameraPath::load(dir / "extra.toml", store()).ok());
  EXPECT_FALSE(CameraPath::load(dir / "missing.toml", store()).ok());
}

TEST(CameraPath, BuiltinPathsWrittenAsKeyframeFilesFlyTheSame) {
  ScratchDir dir;
  for (const auto& name : CameraPath::builtinNames()) {
    auto keys = CameraPath::builtinKeyframes(name);
    ASSERT_TRUE(keys.ok()) << keys.error();
    const std::string file = dir / (name + ".toml");
    std::ofstream(file) << CameraPath::toToml(*keys, name);
    auto read = CameraPath::fromFile(file, store());
    ASSERT_TRUE(read.ok()) << read.error();
    auto builtin = CameraPath::builtin(name, store());
    ASSERT_TRUE(builtin.ok());
    for (double t : {0.0, 0.3, 0.77, 1.0}) {
      const Camera a = builtin->at(t, 1280, 1024), b = read->at(t, 1280, 1024);
      EXPECT_EQ(a.position, b.position) << name << " at " << t;
      EXPECT_EQ(a.target, b.target) << name << " at " << t;
    }
  }
  EXPECT_FALSE(CameraPath::builtinKeyframes("loop-the-loop").ok());
  // A name that needs quoting still gives a file that parses.
  std::ofstream(dir / "odd.toml") << CameraPath::toToml(*CameraPath::builtinKeyframes("zoom"), "it's \"odd\"\n");
  EXPECT_TRUE(CameraPath::fromFile(dir / "odd.toml", store()).ok());
}

namespace {

std::string writeFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path.string();
}

} // namespace

class CameraReplayTest : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    const auto tif = dataDir() / "srtm/N49W124.tif";
    if (!std::filesystem::exists(tif)) {
      return;
    }
    dir_ = std::filesystem::temp_directory_path() / ("parterra-replay-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    auto built = datatools::buildStore({tif.string()}, (dir_ / "n49w124").string(), {}, {});
    ASSERT_TRUE(built.ok()) << built.error();
    auto opened = TileStore::open((dir_ / "n49w124").string());
    ASSERT_TRUE(opened.ok()) << opened.error();
    store_ = std::make_unique<TileStore>(std::move(*opened));
  }
  static void TearDownTestSuite() {
    store_.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  void SetUp() override {
    if (store_ == nullptr) {
      if (inCi()) {
        FAIL() << "real test data missing in CI (set PARTERRA_DATA)";
      }
      GTEST_SKIP() << "real test data missing (set PARTERRA_DATA)";
    }
  }
  static Result<CameraPath> load(const std::string& name, const std::string& text) {
    return CameraPath::load(writeFile(dir_ / name, text), store_->manifest(),
                            [](double col, double row) { return store_->heightAt(col, row); });
  }
  static inline std::filesystem::path dir_;
  static inline std::unique_ptr<TileStore> store_;
};

TEST_F(CameraReplayTest, GeographicAndSampleKeyframesLandWhereTheStoreSaysAndReplayExactly) {
  const GeoFrame frame(store_->manifest());
  // Five cameras, one per frame: lon/lat above the datum, col/row above the ground.
  auto path = load("replay.toml", R"([[keyframe]]
eye = { lon = -123.6, lat = 49.2, alt = 2500 }
target = { lon = -123.5, lat = 49.4, alt = 500 }
[[keyframe]]
eye = { lon = -123.55, lat = 49.25, alt = 2400 }
target = { lon = -123.45, lat = 49.45, alt = 500 }
[[keyframe]]
eye = { col = 600, row = 600, agl = 300 }
target = { col = 700, row = 400, agl = 0 }
[[keyframe]]
eye = { col = 610.5, row = 590.25, agl = 300 }
target = { col = 710, row = 390, alt = 0 }
[[keyframe]]
eye = { u = 0.5, v = 0.5, h = 1, m = 100 }
target = { u = 0.6, v = 0.6 }
)");
  ASSERT_TRUE(path.ok()) << path.error();
  ASSERT_EQ(path->eyes().size(), 5u);
  const auto first = frame.geographicToMetric(49.2, -123.6, 2500);
  EXPECT_EQ(path->eyes()[0], glm::dvec3(first[0], first[1], first[2]));
  const auto ground = store_->heightAt(600, 600);
  ASSERT_TRUE(ground.ok()) << ground.error();
  const auto third = frame.toMetric(600, 600, *ground + 300);
  EXPECT_EQ(path->eyes()[2], glm::dvec3(third[0], third[1], third[2]));
  // lon/lat and col/row agree: the same point both ways.
  const auto xy = frame.sourceXY(600, 600);
  const auto same = frame.geographicToMetric(xy[1], xy[0], 100), bySample = frame.toMetric(600, 600, 100);
  EXPECT_NEAR(glm::length(glm::dvec3(same[0], same[1], same[2]) - glm::dvec3(bySample[0], bySample[1], bySample[2])),
              0.0, 1e-3);
  // --frames 5 flies exactly those cameras: t = f / (frames - 1), as the tools step.
  for (int f = 0; f < 5; ++f) {
    const Camera c = path->at(double(f) / 4.0, 1280, 1024);
    EXPECT_EQ(c.position, path->eyes()[std::size_t(f)]) << "frame " << f;
  }
}

TEST_F(CameraReplayTest, AStraightDownCameraHasNorthUp) {
  auto path = load("down.toml", R"([[keyframe]]
eye = { lon = -123.5, lat = 49.5, alt = 60000 }
target = { lon = -123.5, lat = 49.5, alt = 0 }
)");
  ASSERT_TRUE(path.ok()) << path.error();
  const Camera c = path->at(0.0, 1280, 1024);
  EXPECT_LT(c.forward().z, -0.999);
  EXPECT_GT(c.trueUp().y, 0.999) << "north is up on the screen";
  for (const double v : {c.view()[0][0], c.view()[1][1], c.view()[3][2]}) {
    EXPECT_TRUE(std::isfinite(v));
  }
}

TEST_F(CameraReplayTest, BadAbsoluteKeyframesAreRefusedNamingTheKey) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"eye = { lon = -123.5, lat = 49.5, u = 0.5, alt = 1 }", "mixes relative"},
      {"eye = { lon = -123.5, alt = 1 }", "needs both lon and lat"},
      {"eye = { col = 10, row = 10 }", "needs one of alt"},
      {"eye = { col = 10, row = 10, alt = 1, agl = 1 }", "needs one of alt"},
      {"eye = { col = 1e12, row = 10, alt = 1 }", "eye.col is not a finite number"},
      {"eye = { col = 10, row = 10, agl = nan }", "eye.agl is not a finite number"},
      {"eye = { col = 99999, row = 10, agl = 1 }", "outside the store"},
      {"eye = { u = 0.5, alt = 1 }", "alt and agl go with"},
      {"eye = { lon = -123.5, lat = 49.5, height = 1 }", "eye.height is not one of"},
      // Found by parterra-store-fuzz: a latitude off the globe gave NaN cameras.
      {"eye = { lon = -123.5, lat = 410009.99, alt = 900 }", "is not a place on the globe"},
      {"eye = { lon = 1e6, lat = 49.5, agl = 1 }", "is not a place on the globe"},
  };
  // Found by parterra-store-fuzz under UBSan: toml++ 3.3.0 misbehaves on U+00E9 where whitespace may be.
  auto accent = load("bad.toml", "[[keyframe]]\neye = { u = 0.5 }\ttarget = { u = 0.5 } \xc3\xa9\n");
  ASSERT_FALSE(accent.ok());
  EXPECT_NE(accent.error().find("bad.toml:2:40: byte 0xC3 is not ASCII"), std::string::npos) << accent.error();
  for (const auto& [line, expected] : bad) {
    auto path = load("bad.toml", "[[keyframe]]\n" + line + "\ntarget = { u = 0.5, v = 0.5 }\n");
    ASSERT_FALSE(path.ok()) << line;
    EXPECT_NE(path.error().find("bad.toml: keyframe 1"), std::string::npos) << path.error();
    EXPECT_NE(path.error().find(expected), std::string::npos) << line << ": " << path.error();
  }
  // Geographic coordinates on a store without them; heights above the ground with no heights given.
  const auto file = writeFile(dir_ / "geo.toml", "[[keyframe]]\neye = { lon = 1, lat = 2, alt = 3 }\ntarget = {}\n");
  auto plain = CameraPath::load(file, store());
  ASSERT_FALSE(plain.ok());
  EXPECT_NE(plain.error().find("need a geographic store"), std::string::npos) << plain.error();
  const auto agl = writeFile(dir_ / "agl.toml", "[[keyframe]]\neye = { col = 1, row = 2, agl = 3 }\ntarget = {}\n");
  auto noGround = CameraPath::load(agl, store_->manifest());
  ASSERT_FALSE(noGround.ok());
  EXPECT_NE(noGround.error().find("agl needs the store's heights"), std::string::npos) << noGround.error();
}

// Cameras that render without a view are flown, with a warning naming the
// file and the keyframe: an eye below the ground (geographic, sample and
// relative points alike, the ground found under the eye), an eye on its
// target. Cameras above the ground, or on it, get none.
TEST_F(CameraReplayTest, KeyframesBelowTheGroundOrWithoutADirectionAreWarnedOf) {
  auto path = load("warned.toml", R"([[keyframe]]
eye = { lon = -123.5, lat = 49.5, agl = -50 }
target = { lon = -123.4, lat = 49.5, alt = 0 }
[[keyframe]]
eye = { lon = -123.5, lat = 49.6, alt = 3000 }
target = { lon = -123.5, lat = 49.6, alt = 3000 }
[[keyframe]]
eye = { col = 900, row = 300, agl = -0.5 }
target = { col = 950, row = 300, agl = 0 }
[[keyframe]]
eye = { u = 0.5, v = 0.5, h = 0, m = -100 }
target = { u = 0.6, v = 0.5, h = 0 }
[[keyframe]]
eye = { lon = -123.5, lat = 49.5, agl = 100 }
target = { lon = -123.4, lat = 49.5, alt = 0 }
[[keyframe]]
eye = { col = 900, row = 300, agl = 0 }
target = { col = 950, row = 300, agl = 0 }
[[keyframe]]
eye = { u = 0.5, v = 0.5, h = 1, m = 100 }
target = { u = 0.6, v = 0.5, h = 0 }
)");
  ASSERT_TRUE(path.ok()) << path.error();
  const auto& w = path->warnings();
  std::string all;
  for (const auto& text : w) {
    all += text + "\n";
  }
  ASSERT_EQ(w.size(), 4u) << all;
  auto says = [](const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; };
  EXPECT_TRUE(says(w[0], "warned.toml: keyframe 1: eye is 50.0 m below the ground")) << w[0];
  EXPECT_TRUE(says(w[0], "at col 600.0, row 600.0")) << w[0];
  EXPECT_TRUE(says(w[1], "keyframe 2: eye and target are the same point")) << w[1];
  EXPECT_TRUE(says(w[2], "keyframe 3: eye is 0.5 m below the ground")) << w[2];
  EXPECT_TRUE(says(w[2], "at col 900.0, row 300.0")) << w[2];
  EXPECT_TRUE(says(w[3], "keyframe 4: eye is ")) << w[3];
  EXPECT_TRUE(says(w[3], "m below the ground")) << w[3];
  // Without the ground, only the eye on its target can be told.
  auto noGround = CameraPath::load((dir_ / "warned.toml").string(), store_->manifest());
  EXPECT_FALSE(noGround.ok()) << "agl needs the ground";
  // Built-in paths and plain files: no warning.
  auto turn = CameraPath::load("turn", store_->manifest());
  ASSERT_TRUE(turn.ok());
  EXPECT_TRUE(turn->warnings().empty());
}

// On a store across the antimeridian (N49W124 moved to lon 179.5 .. 180.5),
// a longitude is the same place modulo 360: lon -179.7 and lon 180.3 give
// the same camera, above the datum and above the ground (it was refused).
TEST(CameraPathAntimeridian, LongitudesModulo360AreTheSamePlace) {
  PARTERRA_REQUIRE_DATA(tif, "srtm/N49W124.tif");
  ScratchDir dir;
  const std::string moved = dir / "across.tif";
  ASSERT_EQ(runCommand("gdal_translate -q -a_ullr 179.5 50.0 180.5 49.0 " + quote(tif) + " " + quote(moved)).exitCode,
            0);
  ASSERT_TRUE(datatools::buildStore({moved}, dir / "store", {}, {}).ok());
  auto store = TileStore::open(dir / "store");
  ASSERT_TRUE(store.ok()) << store.error();
  const auto ground = [&](double col, double row) { return store->heightAt(col, row); };
  std::vector<CameraPath> paths;
  for (const std::string lon : {"-179.7", "180.3", "-539.7"}) {
    const std::string file = dir / ("lon" + lon + ".toml");
    std::ofstream(file) << "[[keyframe]]\neye = { lon = " << lon
                        << ", lat = 49.4, alt = 3000 }\ntarget = { lon = " << lon << ", lat = 49.6, agl = 0 }\n";
    auto path = CameraPath::load(file, store->manifest(), ground);
    ASSERT_TRUE(path.ok()) << lon << ": " << path.error();
    paths.push_back(std::move(*path));
  }
  const Camera first = paths.front().at(0.0, 640, 480);
  for (const CameraPath& p : paths) {
    const Camera c = p.at(0.0, 640, 480);
    EXPECT_LT(glm::length(c.position - first.position), 1e-6);
    EXPECT_LT(glm::length(c.target - first.target), 1e-6);
  }
  // Near the store's middle (lon 180), not 360 degrees away.
  EXPECT_LT(glm::length(glm::dvec2(first.position)), 60000.0);
}
