#include <terrain/CameraPath.h>

#include "TestSupport.h"

#include <fstream>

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
