// parterra-view driven under xvfb: a real window (GLX on llvmpipe), scripted.

#include <datatools/Tiler.h>

#include "RasterFiles.h"
#include "TestSupport.h"

#include <cstdlib>

using namespace parterra::test;

TEST(ParterraView, FliesAScriptedSessionUnderXvfbAndWritesAScreenshot) {
  PARTERRA_REQUIRE_DATA(hgt, "srtm/N27E086.hgt");
  if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) {
    if (inCi()) {
      FAIL() << "xvfb-run missing in CI";
    }
    GTEST_SKIP() << "xvfb-run missing";
  }
  ScratchDir dir;
  ASSERT_TRUE(datatools::buildStore({hgt}, dir / "store", {}, {}).ok());
  const std::string view = std::string(PARTERRA_VIEW_EXE);
  const auto r =
      runCommand("xvfb-run -a -s '-screen 0 800x600x24' " + view + " " + quote(dir / "store") +
                 " --width 400 --height 300 --frames 25 --toggle lod,bounds --screenshot " + quote(dir / "shot.png"));
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const Raster shot = readRaster(dir / "shot.png");
  ASSERT_EQ(shot.width, 400) << r.output;
  ASSERT_EQ(shot.height, 300);
  // The Himalaya fill the lower part of the view: not all sky (band 1, red).
  std::size_t differing = 0;
  for (int y = shot.height / 2; y < shot.height; ++y) {
    differing += shot.at(200, y) != shot.at(200, 0) ? 1 : 0;
  }
  EXPECT_GT(differing, 50u) << "the bottom half of the centre column should be terrain";
  const auto bad = runCommand(view + " " + quote(dir / "store") + " --toggle sparkles");
  EXPECT_NE(bad.exitCode, 0);
}
