#include <datatools/Synth.h>
#include <datatools/Tiler.h>
#include <terrain/TileStore.h>

#include "RasterFiles.h"
#include "TestSupport.h"

#include <cmath>
#include <cstdio>
#include <fstream>

using namespace parterra::test;

TEST(Synth, WritesADeterministicProjectedInt16Dem) {
  ScratchDir dir;
  datatools::SynthOptions o;
  o.size = 513;
  o.seed = 3;
  ASSERT_TRUE(datatools::synthesize(dir / "a.tif", o, {}).ok());
  o.threads = 1;
  ASSERT_TRUE(datatools::synthesize(dir / "b.tif", o, {}).ok());
  const Raster a = readRaster(dir / "a.tif"), b = readRaster(dir / "b.tif");
  ASSERT_EQ(a.width, 513);
  ASSERT_EQ(a.height, 513);
  EXPECT_EQ(a.values, b.values) << "thread count must not change the terrain";
  EXPECT_DOUBLE_EQ(a.geoTransform[1], 30.0);
  // The file holds synthHeight, rounded.
  for (const auto& [x, y] : {std::pair{0, 0}, std::pair{100, 200}, std::pair{512, 512}}) {
    EXPECT_NEAR(a.at(x, y), datatools::synthHeight(o, x, y), 0.5 + 1e-9);
  }
  // Real relief, not a plane.
  double mean = 0;
  for (double v : a.values) {
    mean += v;
  }
  mean /= double(a.values.size());
  double var = 0;
  for (double v : a.values) {
    var += (v - mean) * (v - mean);
  }
  EXPECT_GT(std::sqrt(var / double(a.values.size())), 50.0);
  o.seed = 4;
  ASSERT_TRUE(datatools::synthesize(dir / "c.tif", o, {}).ok());
  EXPECT_NE(readRaster(dir / "c.tif").values, a.values);
  EXPECT_EQ(dir.list(), (std::vector<std::string>{"a.tif", "b.tif", "c.tif"})); // no partial files left
}

TEST(Synth, RefineGivesTheSameLandscapeWithFinerDetail) {
  // 2049^2 refined 4x against 513^2: every 4th sample of the fine DEM is the coarse DEM plus only
  // the new, finest octaves (metres of detail on a relief of hundreds of metres).
  datatools::SynthOptions coarse;
  coarse.size = 513;
  datatools::SynthOptions fine = coarse;
  fine.size = 2049;
  fine.refine = 4;
  double sumSq = 0, maxDiff = 0, varSum = 0, mean = 0;
  int n = 0;
  for (int y = 0; y < 513; y += 8) {
    for (int x = 0; x < 513; x += 8) {
      const double c = datatools::synthHeight(coarse, x, y);
      const double d = datatools::synthHeight(fine, 4.0 * x, 4.0 * y) - c;
      sumSq += d * d;
      maxDiff = std::max(maxDiff, std::abs(d));
      mean += c;
      varSum += c * c;
      ++n;
    }
  }
  mean /= n;
  const double relief = std::sqrt(varSum / n - mean * mean);
  const double rms = std::sqrt(sumSq / n);
  RecordProperty("rms", std::to_string(rms));
  std::printf("refine 4: rms %.2f m, max %.2f m, relief (std) %.1f m\n", rms, maxDiff, relief);
  EXPECT_GT(relief, 50.0);
  EXPECT_GT(rms, 0.5) << "the refined DEM adds detail";
  EXPECT_LT(rms, 0.01 * relief);
  EXPECT_LT(maxDiff, 0.05 * relief);
  fine.refine = 0;
  ScratchDir dir;
  auto bad = datatools::synthesize(dir / "bad.tif", fine, {});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("refine 0 out of range"), std::string::npos) << bad.error();
  EXPECT_TRUE(dir.list().empty());
}

TEST(Synth, TilesIntoAProjectedStore) {
  ScratchDir dir;
  datatools::SynthOptions o;
  o.size = 1025;
  ASSERT_TRUE(datatools::synthesize(dir / "dem.tif", o, {}).ok());
  auto r = datatools::buildStore({dir / "dem.tif"}, dir / "store", {}, {});
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->manifest.frame, terrain::FrameKind::Projected);
  EXPECT_NEAR(r->manifest.metricBounds[3] - r->manifest.metricBounds[0], 1024 * 30.0, 1e-6);
  EXPECT_EQ(r->manifest.filledVoids, 0u);
}

TEST(Synth, UnwritablePathIsAnError) {
  datatools::SynthOptions o;
  o.size = 65;
  auto r = datatools::synthesize("/nonexistent-dir/x.tif", o, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("/nonexistent-dir/x.tif"), std::string::npos) << r.error();
}

TEST(Synth, TilerStaysWithinItsMemoryBudgetOutOfCore) {
  PARTERRA_SKIP_MEMORY_BUDGET_UNDER_ASAN();
  ScratchDir dir;
  datatools::SynthOptions o;
  o.size = 4097;
  ASSERT_TRUE(datatools::synthesize(dir / "dem.tif", o, {}).ok());
  for (const int budget : {128, 192}) {
    const auto r = runTile("build " + quote(dir / "dem.tif") + " -o " + quote(dir / "store") + " --force --memory " +
                           std::to_string(budget) + "M");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    double peak = 0, reported = 0;
    const auto at = r.output.find("peak memory ");
    ASSERT_NE(at, std::string::npos) << r.output;
    ASSERT_EQ(std::sscanf(r.output.c_str() + at, "peak memory %lf MiB (budget %lf MiB)", &peak, &reported), 2);
    EXPECT_EQ(reported, budget);
    EXPECT_LE(peak, budget) << r.output;
    EXPECT_NE(r.output.find("blocks"), std::string::npos);
  }
  // And the store is whole.
  EXPECT_EQ(runTile("verify " + quote(dir / "store")).exitCode, 0);
}
