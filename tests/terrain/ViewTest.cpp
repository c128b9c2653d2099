// parterra-view driven under xvfb: a real window (GLX on llvmpipe), scripted.

#include <datatools/Tiler.h>

#include "RasterFiles.h"
#include "TestSupport.h"

#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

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
  const auto badCodec = runCommand(view + " " + quote(dir / "store") + " --codec jpeg");
  EXPECT_NE(badCodec.exitCode, 0);
  EXPECT_NE(badCodec.output.find("--codec"), std::string::npos) << badCodec.output;

  // The ROI and codec overlay: what a rank would read back and send. The
  // Turn view has sky above the terrain, so ROI reads back less than the
  // frame, and the frame codes to fewer bytes than raw.
  const auto preview = runCommand("xvfb-run -a -s '-screen 0 800x600x24' " + view + " " + quote(dir / "store") +
                                  " --width 400 --height 300 --frames 25 --toggle roi,codec --codec rle-swizzle "
                                  "--screenshot " +
                                  quote(dir / "preview.png"));
  ASSERT_EQ(preview.exitCode, 0) << preview.output;
  const auto roi = preview.output.find("ROI: ");
  ASSERT_NE(roi, std::string::npos) << preview.output;
  const double share = std::stod(preview.output.substr(preview.output.find(" rectangles, ", roi) + 13));
  EXPECT_GT(share, 0.0) << preview.output;
  EXPECT_LT(share, 100.0) << preview.output;
  const auto codec = preview.output.find("codec rle-swizzle: ratio ");
  ASSERT_NE(codec, std::string::npos) << preview.output;
  EXPECT_GT(std::stod(preview.output.substr(codec + 25)), 1.0) << preview.output;
  EXPECT_EQ(preview.output.find("does not decode"), std::string::npos) << preview.output;

  // Rank colours: the shares of 3 ranks under lod-aware, tinted; equal
  // triangles per rank within a few tiles' worth.
  for (const std::string mode : {"sort-last", "sort-first"}) {
    const auto ranks = runCommand("xvfb-run -a -s '-screen 0 800x600x24' " + view + " " + quote(dir / "store") +
                                  " --width 400 --height 300 --frames 25 --toggle ranks --ranks 3 --balance-mode " +
                                  mode + " --screenshot " + quote(dir / ("ranks-" + mode + ".png")));
    ASSERT_EQ(ranks.exitCode, 0) << ranks.output;
    const auto line = ranks.output.find("3 ranks, " + mode + ", lod-aware: triangles per rank ");
    ASSERT_NE(line, std::string::npos) << ranks.output;
    std::istringstream counts(ranks.output.substr(ranks.output.find("rank ", line + 10) + 5));
    std::vector<double> perRank(3);
    counts >> perRank[0] >> perRank[1] >> perRank[2];
    const double mean = (perRank[0] + perRank[1] + perRank[2]) / 3;
    EXPECT_GT(mean, 0) << ranks.output;
    for (const double t : perRank) {
      EXPECT_NEAR(t / mean, 1.0, 0.25) << mode << ": " << ranks.output;
    }
  }
  // Numbers out of range are refused before a window opens, naming the option.
  for (const std::string args :
       {"--frames -3", "--width -5", "--height 0", "--width 100000", "--threshold nan", "--threshold -1"}) {
    const auto refused = runCommand(view + " " + quote(dir / "store") + " " + args);
    EXPECT_NE(refused.exitCode, 0) << args;
    EXPECT_NE(refused.output.find(args.substr(0, args.find(' '))), std::string::npos) << args << ": " << refused.output;
  }
  // A scripted run whose screenshot cannot be written fails, saying where.
  const auto unwritable =
      runCommand("xvfb-run -a -s '-screen 0 800x600x24' " + view + " " + quote(dir / "store") +
                 " --width 200 --height 150 --frames 2 --screenshot " + quote(dir / "no-such-dir" + "/shot.png"));
  EXPECT_NE(unwritable.exitCode, 0) << unwritable.output;
  EXPECT_NE(unwritable.output.find("no-such-dir"), std::string::npos) << unwritable.output;
  const auto badRanks = runCommand(view + " " + quote(dir / "store") + " --ranks 9 --frames 1");
  EXPECT_NE(badRanks.exitCode, 0);
  EXPECT_NE(badRanks.output.find("--ranks"), std::string::npos) << badRanks.output;
}
