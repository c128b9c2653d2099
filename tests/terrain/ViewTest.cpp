// parterra-view driven under xvfb: a real window (GLX on llvmpipe), scripted;
// alone and under mpirun.

#include <datatools/Tiler.h>
#include <terrain/Image.h>
#include <terrain/gl/ImageFile.h>

#include "RasterFiles.h"
#include "TestSupport.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

using namespace parterra::test;

// A store of a real DEM (the Himalaya, N27E086) for the viewer to fly over,
// and xvfb-run for its window (in CI both must be there).
class ParterraView : public ::testing::Test {
protected:
  void SetUp() override {
    PARTERRA_REQUIRE_DATA(hgt, "srtm/N27E086.hgt");
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) {
      if (inCi()) {
        FAIL() << "xvfb-run missing in CI";
      }
      GTEST_SKIP() << "xvfb-run missing";
    }
    ASSERT_TRUE(datatools::buildStore({hgt}, dir / "store", {}, {}).ok());
  }
  ScratchDir dir;
};

TEST_F(ParterraView, FliesAScriptedSessionUnderXvfbAndWritesAScreenshot) {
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
  // Alone, rank colours preview strips or ranges; hybrid's both run under mpirun.
  const auto hybridAlone = runCommand(view + " " + quote(dir / "store") + " --mode hybrid");
  EXPECT_NE(hybridAlone.exitCode, 0);
  EXPECT_NE(hybridAlone.output.find("hybrid runs under mpirun"), std::string::npos) << hybridAlone.output;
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
                                  " --width 400 --height 300 --frames 25 --toggle ranks --ranks 3 --mode " + mode +
                                  " --screenshot " + quote(dir / ("ranks-" + mode + ".png")));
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

// Under mpirun the ranks draw the viewer's frames together, and rank 0's
// window shows the composited frame (its screenshot holds it): the frame the
// viewer draws alone, bit for bit in sort-first and within depth ties in
// sort-last, whatever the compositor, with ROI and the codec chosen per frame.
TEST_F(ParterraView, UnderMpirunTheRanksDrawTheFrameTheViewerDrawsAlone) {
  const std::string view = std::string(PARTERRA_VIEW_EXE) + " " + quote(dir / "store") +
                           " --width 320 --height 256 --frames 3 --complete --screenshot ";
  const std::string xvfb = "xvfb-run -a -s '-screen 0 800x600x24' ";
  const auto alone = runCommand(xvfb + view + quote(dir / "alone.png"));
  ASSERT_EQ(alone.exitCode, 0) << alone.output;
  auto reference = terrain::gl::readPng(dir / "alone.png");
  ASSERT_TRUE(reference.ok()) << reference.error();

  struct Case {
    int ranks;
    std::string mode, flags;
  };
  for (const Case& c : {Case{3, "sort-first", ""}, Case{2, "sort-last", "--set compositor=direct-send"},
                        Case{3, "sort-last", "--set compositor=binary-swap --toggle roi --codec auto"},
                        Case{5, "sort-last", "--set compositor=serial --balancer static"}}) {
    const std::string what = std::to_string(c.ranks) + " ranks, " + c.mode + " " + c.flags;
    const std::string shot = dir / ("ranks-" + std::to_string(c.ranks) + "-" + c.mode + ".png");
    const auto r = runCommand(mpirun(c.ranks, xvfb) + view + quote(shot) + " --mode " + c.mode + " " + c.flags);
    ASSERT_EQ(r.exitCode, 0) << what << ": " << r.output;
    // Every rank drew a share.
    const std::string balancer = c.flags.find("static") != std::string::npos ? "static" : "lod-aware";
    const auto line =
        r.output.find(std::to_string(c.ranks) + " ranks, " + c.mode + ", " + balancer + ": triangles per rank ");
    ASSERT_NE(line, std::string::npos) << what << ": " << r.output;
    std::istringstream counts(r.output.substr(r.output.find("rank ", line + 10) + 5));
    for (int k = 0; k < c.ranks; ++k) {
      double t = 0;
      counts >> t;
      EXPECT_GT(t, 0) << what << ", rank " << k << ": " << r.output;
    }
    auto frame = terrain::gl::readPng(shot);
    ASSERT_TRUE(frame.ok()) << what << ": " << frame.error();
    const terrain::ImageError e = terrain::imageError(*frame, *reference);
    if (c.mode == "sort-first") {
      EXPECT_EQ(e.differing, 0u) << what;
    } else {
      EXPECT_LE(e.differingShare(), 0.001) << what;
    }
  }

  // Rank colours: every rank applies the header's toggles, so every strip
  // of the frame is tinted (a rank that drew untinted would leave its
  // columns as in the frame without colours).
  {
    const std::string shot = dir / "tinted.png";
    const auto r = runCommand(mpirun(3, xvfb) + view + quote(shot) + " --mode sort-first --toggle ranks");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    auto tinted = terrain::gl::readPng(shot);
    auto plain = terrain::gl::readPng(dir / "ranks-3-sort-first.png");
    ASSERT_TRUE(tinted.ok() && plain.ok());
    ASSERT_EQ(tinted->width, plain->width);
    int columns = 0;
    for (int x = 0; x < plain->width; ++x) {
      bool differs = false;
      for (int y = 0; y < plain->height && !differs; ++y) {
        const std::size_t at = (std::size_t(y) * std::size_t(plain->width) + std::size_t(x)) * 4;
        differs = !std::equal(plain->rgba.begin() + std::ptrdiff_t(at), plain->rgba.begin() + std::ptrdiff_t(at + 3),
                              tinted->rgba.begin() + std::ptrdiff_t(at));
      }
      columns += differs ? 1 : 0;
    }
    EXPECT_GE(columns, plain->width * 95 / 100) << "columns with a tinted pixel, of " << plain->width;
  }
  // A file starts from configs.md's defaults, as parterra-render reads it
  // (static here), not from the viewer's own (lod-aware).
  {
    const auto r = runCommand(mpirun(1, xvfb) + view + quote(dir / "single.png") + " --config " +
                              std::string(PARTERRA_SOURCE_DIR) + "/configs/1-rank.single.toml");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("1 ranks, single, static: triangles per rank"), std::string::npos) << r.output;
  }
  // --set is the top layer: over the flags.
  {
    const auto r =
        runCommand(mpirun(2, xvfb) + view + quote(dir / "set.png") + " --balancer static --set balancer=time-based");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("2 ranks, sort-last, time-based: triangles per rank"), std::string::npos) << r.output;
  }
}

// Run flags that only make sense alone, or only under mpirun, are refused;
// an error on one rank, or rank 0's window that cannot open, ends every rank.
TEST_F(ParterraView, UnderMpirunFlagsOfOneLaunchAndOneRanksErrorsEndEveryRank) {
  const std::string view = std::string(PARTERRA_VIEW_EXE) + " " + quote(dir / "store") +
                           " --width 320 --height 256 --frames 3 --complete --screenshot ";
  const auto ranksFlag = runCommand(mpirun(2) + view + quote(dir / "x.png") + " --ranks 3");
  EXPECT_NE(ranksFlag.exitCode, 0);
  EXPECT_NE(ranksFlag.output.find("--ranks: under mpirun"), std::string::npos) << ranksFlag.output;
  const auto badKey = runCommand(mpirun(2) + view + quote(dir / "x.png") + " --set sparkles=1");
  EXPECT_NE(badKey.exitCode, 0);
  EXPECT_NE(badKey.output.find("unknown key sparkles"), std::string::npos) << badKey.output;
  const auto unused = runCommand(mpirun(3) + view + quote(dir / "x.png") + " --set render.frames=5");
  EXPECT_NE(unused.exitCode, 0);
  EXPECT_NE(unused.output.find("parterra-view does not use render.frames"), std::string::npos) << unused.output;
  const auto freeze = runCommand(mpirun(2) + view + quote(dir / "x.png") + " --toggle freeze");
  EXPECT_NE(freeze.exitCode, 0);
  EXPECT_NE(freeze.output.find("--toggle freeze: one rank only"), std::string::npos) << freeze.output;
  const std::string configs = std::string(PARTERRA_SOURCE_DIR) + "/configs/";
  for (const std::string& flag :
       {std::string(" --set compositor=serial"), " --config " + configs + "2-rank.sort-first.toml"}) {
    const auto refused = runCommand(view + quote(dir / "x.png") + flag);
    EXPECT_NE(refused.exitCode, 0) << flag;
    EXPECT_NE(refused.output.find("start parterra-view under mpirun"), std::string::npos)
        << flag << ": " << refused.output;
  }
  // An error on one rank only (a file missing on its node, a mistyped flag)
  // ends every rank, naming the rank, within a minute.
  for (const auto& [rankOne, shown] :
       {std::pair{std::string("--config /nonexistent/run.toml"), std::string("rank 1: /nonexistent/run.toml")},
        std::pair{std::string("--bogus-flag"), std::string("rank 1: ")}}) {
    // Double quotes for sh -c: the viewer's command line holds single-quoted paths.
    const auto r = runCommand(mpirun(2, "", 60) + R"(sh -c "if [ \"\$OMPI_COMM_WORLD_RANK\" = 1 ]; then a=')" +
                              rankOne + R"('; else a=''; fi; exec )" + view + quote(dir / "one.png") + R"( \$a")");
    EXPECT_NE(r.exitCode, 0) << rankOne << ": " << r.output;
    EXPECT_NE(r.exitCode, 124) << rankOne << ": timed out: the other ranks waited";
    EXPECT_NE(r.output.find(shown), std::string::npos) << rankOne << ": " << r.output;
  }
  // Rank 0 cannot open its window: every rank ends, with rank 0 saying why
  // (within a minute: the test's own timeout is longer).
  const auto noDisplay = runCommand("env -u DISPLAY " + mpirun(3, "", 60) + view + quote(dir / "x.png"));
  EXPECT_NE(noDisplay.exitCode, 0);
  EXPECT_NE(noDisplay.exitCode, 124) << "timed out: a rank waited for the window";
  EXPECT_NE(noDisplay.output.find("rank 0: GLFW cannot start"), std::string::npos) << noDisplay.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
}

// A store whose pack is cut short: the viewer, alone and under mpirun, says
// which reads failed and exits 1 as parterra-render does (it exited 0).
TEST_F(ParterraView, AStoreWithATruncatedPackEndsTheSessionWithAnError) {
  const std::string pack = dir / "store" + "/tiles.pack";
  std::filesystem::resize_file(pack, std::filesystem::file_size(pack) / 2);
  const std::string xvfb = "xvfb-run -a -s '-screen 0 800x600x24' ";
  const std::string view = std::string(PARTERRA_VIEW_EXE) + " " + quote(dir / "store") +
                           " --width 320 --height 256 --frames 5 --screenshot ";
  for (const int ranks : {1, 3}) {
    const auto r = runCommand((ranks == 1 ? xvfb : mpirun(ranks, xvfb)) + view + quote(dir / "cut.png"));
    EXPECT_EQ(r.exitCode, 1) << ranks << " ranks: " << r.output;
    EXPECT_NE(r.output.find("truncated pack"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("tile read(s) failed (above)"), std::string::npos) << r.output;
  }
}

// At 640x480 the overlay wraps: the screenshot with it (--screenshot-overlay)
// holds its text, compass and scale bar, none of it cut at the window's edge;
// --path plays the path a frame a frame.
TEST_F(ParterraView, At640x480TheOverlayFitsTheScreenshotAndAPathPlays) {
  const std::string view = "xvfb-run -a -s '-screen 0 800x600x24' " + std::string(PARTERRA_VIEW_EXE) + " " +
                           quote(dir / "store") + " --size 640x480 --toggle help,lod --screenshot-overlay";
  const auto r = runCommand(view + " --frames 3 --screenshot " + quote(dir / "overlay.png"));
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("camera 27."), std::string::npos) << "the camera readout, in degrees north: " << r.output;
  const auto shot = terrain::gl::readPng(dir / "overlay.png");
  ASSERT_TRUE(shot.ok()) << shot.error();
  ASSERT_EQ(shot->width, 640);
  ASSERT_EQ(shot->height, 480);
  // The text's colour (255, 255, 217): many pixels, and none in the last
  // columns, where a line running past the window would be cut.
  std::size_t text = 0, atTheEdge = 0, northMark = 0;
  for (int y = 0; y < shot->height; ++y) {
    for (int x = 0; x < shot->width; ++x) {
      const std::uint8_t* p = shot->rgba.data() + (std::size_t(y) * 640 + std::size_t(x)) * 4;
      const bool isText = p[0] == 255 && p[1] == 255 && p[2] == 217;
      const bool isNorth = p[0] == 242 && p[1] == 64 && p[2] == 51; // the compass's north half
      text += isText ? 1 : 0;
      atTheEdge += isText && x >= 636 ? 1 : 0;
      northMark += isNorth && x > 560 && y > 400 ? 1 : 0;
    }
  }
  EXPECT_GT(text, 3000u) << "the overlay's text is in the screenshot";
  EXPECT_EQ(atTheEdge, 0u) << "text reaches the window's right edge: a line was not wrapped";
  EXPECT_GT(northMark, 20u) << "the compass, bottom right";
  // The path advances one frame a frame: frame 5 of zoom after 5 frames, a different view.
  const auto played = runCommand(view + " --path zoom --frames 5 --screenshot " + quote(dir / "played.png"));
  ASSERT_EQ(played.exitCode, 0) << played.output;
  EXPECT_NE(played.output.find("path zoom: frame 5/60"), std::string::npos) << played.output;
  const auto first = runCommand(view + " --path zoom --frames 1 --screenshot " + quote(dir / "first.png"));
  ASSERT_EQ(first.exitCode, 0) << first.output;
  EXPECT_NE(first.output.find("path zoom: frame 1/60"), std::string::npos) << first.output;
  const auto a = terrain::gl::readPng(dir / "played.png"), b = terrain::gl::readPng(dir / "first.png");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_GT(terrain::imageError(*a, *b).differingShare(), 0.05) << "the camera moved along the path";
}
