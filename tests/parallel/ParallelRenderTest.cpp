// parterra-render under mpirun on real DEMs: sort-first frames equal the
// single rank's bit for bit, sort-last frames differ in at most 0.1 % of
// pixels (depth ties), every compositor gives the same image, every rank
// selects the same rendering set, and failures end the run with a message.

#include "TestSupport.h"

#include <parallel/render/ParallelRenderer.h>

#include <terrain/Image.h>
#include <terrain/Process.h>
#include <terrain/gl/ImageFile.h>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <tuple>

#include <unistd.h>

namespace {

using parterra::test::dataDir;
using parterra::test::mpirun;
using parterra::test::quote;
using parterra::test::runCommand;
using parterra::test::runTile;

const std::string kRender = PARTERRA_RENDER_EXE;
// Small frames keep the suite fast; the path and the LOD are the real ones.
const std::string kView = " --path turn --frames 3 --size 320x256 --threshold 1 --complete";

struct Store {
  std::string path;
  std::string reference; // single-rank frames of kView
};

std::filesystem::path scratch() {
  return std::filesystem::temp_directory_path() / ("parterra-parallel-" + std::to_string(::getpid()));
}

// Stores and single-rank references shared by the test processes (ctest
// runs each test alone): built once under the build folder, keyed by the
// tools' build times so a rebuilt tool never meets stale frames, and put in
// place by one rename so that tests running side by side never see half.
std::filesystem::path fixtures(const std::string& name) {
  const auto stamp = [](const char* file) {
    return std::to_string(std::filesystem::last_write_time(file).time_since_epoch().count());
  };
  return std::filesystem::path(PARTERRA_FIXTURE_DIR) /
         (name + "-" + stamp(PARTERRA_RENDER_EXE) + "-" + stamp(PARTERRA_TILE_EXE));
}

// Tiles a dataset and renders the single-rank reference, once.
const Store& store(const std::string& name) {
  static std::map<std::string, Store> stores;
  if (auto it = stores.find(name); it != stores.end()) {
    return it->second;
  }
  Store s;
  const auto ready = fixtures(name);
  s.path = (ready / "store").string();
  s.reference = (ready / "single").string();
  if (std::filesystem::exists(ready)) {
    return stores.emplace(name, s).first->second;
  }
  const auto dir = ready.string() + ".partial-" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string storeDir = dir + "/store", single = dir + "/single";
  std::string inputs;
  if (name == "n49") {
    inputs = quote((dataDir() / "srtm/N49W124.tif").string()) + " " + quote((dataDir() / "srtm/N49W123.tif").string());
  } else {
    inputs = quote((dataDir() / "puget_sound/ps_height_1k.png").string()) + " --spacing 160 --height-scale 0.1";
  }
  const auto built = runTile("build " + inputs + " -o " + quote(storeDir));
  EXPECT_EQ(built.exitCode, 0) << built.output;
  const auto rendered = runCommand(kRender + " " + quote(storeDir) + kView + " --gl osmesa -o " + quote(single));
  EXPECT_EQ(rendered.exitCode, 0) << rendered.output;
  std::error_code ec;
  std::filesystem::rename(dir, ready, ec); // another test process may have been first: then use its
  std::filesystem::remove_all(dir, ec);
  return stores.emplace(name, s).first->second;
}

struct RunResult {
  int exitCode = -1;
  std::string output;
  std::vector<nlohmann::json> lines; // stats.jsonl
};

RunResult runParallel(const Store& s, int ranks, const std::string& args, const std::string& out,
                      const std::string& compareTo) {
  RunResult r;
  const auto c = runCommand(mpirun(ranks) + kRender + " " + quote(s.path) + kView + " " + args + " -o " + quote(out) +
                            " --compare-to " + quote(compareTo));
  r.exitCode = c.exitCode;
  r.output = c.output;
  std::ifstream in(out + "/stats.jsonl");
  for (std::string line; std::getline(in, line);) {
    r.lines.push_back(nlohmann::json::parse(line));
  }
  return r;
}

bool haveData() { return std::filesystem::exists(dataDir() / "srtm/N49W124.tif"); }

// The real data, and the scratch folder removed after each suite.
class RealDataTest : public ::testing::Test {
protected:
  static void TearDownTestSuite() {
    std::error_code ec;
    std::filesystem::remove_all(scratch(), ec);
  }
  void SetUp() override {
    if (!haveData()) {
      if (parterra::test::inCi()) {
        FAIL() << "real test data missing in CI (set PARTERRA_DATA)";
      }
      GTEST_SKIP() << "real test data missing (set PARTERRA_DATA)";
    }
  }
};

class ParallelRenderTest : public RealDataTest, public ::testing::WithParamInterface<std::tuple<std::string, int>> {};

// Every rank's line of each frame names the same rendering set.
void expectOneSetPerFrame(const RunResult& r, int ranks, int frames) {
  ASSERT_EQ(r.lines.size(), std::size_t(ranks) * std::size_t(frames)) << r.output;
  for (int f = 0; f < frames; ++f) {
    const auto& first = r.lines[std::size_t(f) * std::size_t(ranks)];
    EXPECT_EQ(first["rank"], 0);
    for (int k = 1; k < ranks; ++k) {
      const auto& line = r.lines[std::size_t(f) * std::size_t(ranks) + std::size_t(k)];
      EXPECT_EQ(line["rank"], k);
      EXPECT_EQ(line["frame"], first["frame"]);
      EXPECT_EQ(line["set_hash"], first["set_hash"]) << "rank " << k << " selected another set in frame " << f;
    }
  }
}

TEST_P(ParallelRenderTest, SortFirstEqualsTheSingleRankBitForBit) {
  const auto& [name, ranks] = GetParam();
  const Store& s = store(name);
  const std::string out = (scratch() / name / ("sort-first-" + std::to_string(ranks))).string();
  const RunResult r = runParallel(s, ranks, "--mode sort-first", out, s.reference);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  expectOneSetPerFrame(r, ranks, 3);
  for (const auto& line : r.lines) {
    if (line["rank"] == 0) {
      EXPECT_EQ(line["differing_share"].get<double>(), 0.0) << "frame " << line["frame"] << "\n" << r.output;
    }
    EXPECT_EQ(line["missing"], 0);
  }
}

TEST_P(ParallelRenderTest, SortLastDiffersOnlyInDepthTiesAndCoversTheSetOnce) {
  const auto& [name, ranks] = GetParam();
  const Store& s = store(name);
  const std::string out = (scratch() / name / ("sort-last-" + std::to_string(ranks))).string();
  const RunResult r = runParallel(s, ranks, "--mode sort-last --compositor direct-send", out, s.reference);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  expectOneSetPerFrame(r, ranks, 3);
  for (int f = 0; f < 3; ++f) {
    // The ranges split the set: tiles over the ranks add up to the set's.
    int tiles = 0;
    for (int k = 0; k < ranks; ++k) {
      tiles += r.lines[std::size_t(f) * std::size_t(ranks) + std::size_t(k)]["tiles"].get<int>();
      EXPECT_EQ(r.lines[std::size_t(f) * std::size_t(ranks) + std::size_t(k)]["substitutions"],
                0); // --complete: all resident
    }
    const auto& first = r.lines[std::size_t(f) * std::size_t(ranks)];
    EXPECT_GT(tiles, 0);
    EXPECT_LE(first["differing_share"].get<double>(), 0.001) << "frame " << f << "\n" << r.output;
  }
}

INSTANTIATE_TEST_SUITE_P(RanksAndDems, ParallelRenderTest,
                         ::testing::Combine(::testing::Values("n49", "puget"), ::testing::Values(1, 2, 3, 5)),
                         [](const auto& p) {
                           return std::get<0>(p.param) + "_" + std::to_string(std::get<1>(p.param)) + "ranks";
                         });

// The EGL context draws what OSMesa draws: here Mesa's surfaceless platform
// (llvmpipe), bit for bit; on a machine with a GPU its device (only close).
class GlContextTest : public ParallelRenderTest {};

nlohmann::json runJson(const std::string& out) {
  std::ifstream in(out + "/run.json");
  return nlohmann::json::parse(in, nullptr, false);
}

TEST_P(GlContextTest, EglDrawsTheSameFramesAsOsMesa) {
  const auto& [name, ranks] = GetParam();
  const Store& s = store(name);
  const std::string out = (scratch() / name / ("egl-" + std::to_string(ranks))).string();
  const std::string launch = ranks > 1 ? mpirun(ranks) : "";
  const auto r = runCommand(launch + kRender + " " + quote(s.path) + kView + (ranks > 1 ? " --mode sort-first" : "") +
                            " --gl egl -o " + quote(out) + " --compare-to " + quote(s.reference));
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const auto run = runJson(out);
  ASSERT_FALSE(run.is_discarded()) << out << "/run.json";
  ASSERT_EQ(run["contexts"].size(), std::size_t(ranks)) << run.dump();
  bool onGpu = false;
  for (const auto& c : run["contexts"]) {
    EXPECT_EQ(c["api"], "egl");
    EXPECT_EQ(c["version"].get<std::string>().rfind("4.", 0), 0u) << c.dump();
    onGpu = onGpu || c["platform"] == "device";
  }
  EXPECT_NE(r.output.find("OpenGL egl"), std::string::npos) << r.output;
  for (int f = 0; f < 3; ++f) {
    char frame[32];
    std::snprintf(frame, sizeof frame, "/frame-%04d.png", f);
    auto egl = terrain::gl::readPng(out + frame);
    auto osmesa = terrain::gl::readPng(s.reference + frame);
    ASSERT_TRUE(egl.ok() && osmesa.ok()) << frame;
    const auto e = terrain::imageError(*egl, *osmesa);
    if (onGpu) {
      EXPECT_GE(e.psnr, 30.0) << "frame " << f << " on " << run.dump(); // another rasteriser: close, not equal
    } else {
      EXPECT_EQ(egl->rgba, osmesa->rgba) << "frame " << f << ": " << e.differing << " pixels differ";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(DemsAndRanks, GlContextTest,
                         ::testing::Combine(::testing::Values("n49", "puget"), ::testing::Values(1, 3)),
                         [](const auto& p) {
                           return std::get<0>(p.param) + "_" + std::to_string(std::get<1>(p.param)) + "ranks";
                         });

TEST_F(ParallelRenderTest, EglThatCannotStartIsAnErrorAndAutoFallsBackSayingWhy) {
  const Store& s = store("n49");
  const std::string missing = " PARTERRA_EGL_LIBRARY=/nonexistent/libEGL.so.1 ";
  const std::string out = (scratch() / "n49" / "gl-fallback").string();
  const auto egl =
      runCommand("env" + missing + kRender + " " + quote(s.path) + kView + " --gl egl -o " + quote(out + "-egl"));
  EXPECT_EQ(egl.exitCode, 1) << egl.output;
  EXPECT_NE(egl.output.find("error: --gl egl: EGL: cannot load /nonexistent/libEGL.so.1"), std::string::npos)
      << egl.output;
  EXPECT_FALSE(std::filesystem::exists(out + "-egl/stats.jsonl"));

  const auto fallback = runCommand("env" + missing + kRender + " " + quote(s.path) + kView + " --gl auto -o " +
                                   quote(out) + " --compare-to " + quote(s.reference));
  ASSERT_EQ(fallback.exitCode, 0) << fallback.output;
  EXPECT_NE(fallback.output.find("auto: EGL: cannot load /nonexistent/libEGL.so.1"), std::string::npos)
      << fallback.output;
  EXPECT_NE(fallback.output.find("using OSMesa"), std::string::npos) << fallback.output;
  EXPECT_NE(fallback.output.find("at most 0.0000 % of pixels differ"), std::string::npos) << fallback.output;
  const auto run = runJson(out);
  ASSERT_FALSE(run.is_discarded());
  EXPECT_EQ(run["contexts"][0]["api"], "osmesa");
  EXPECT_NE(run["contexts"][0]["note"].get<std::string>().find("cannot load"), std::string::npos);

  // Without a driver behind libEGL (libglvnd with no vendor file) the error says so.
  const auto noDriver = runCommand("env __EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent.json " + kRender + " " +
                                   quote(s.path) + kView + " --gl egl -o " + quote(out + "-nodriver"));
  EXPECT_EQ(noDriver.exitCode, 1) << noDriver.output;
  EXPECT_NE(noDriver.output.find("no EGL driver is installed"), std::string::npos) << noDriver.output;

  // A GPU index for the CPU context is refused, not ignored.
  const auto cpuGpu =
      runCommand(kRender + " " + quote(s.path) + kView + " --gl osmesa --gpu 1 -o " + quote(out + "-x"));
  EXPECT_EQ(cpuGpu.exitCode, 1) << cpuGpu.output;
  EXPECT_NE(cpuGpu.output.find("gl = \"osmesa\""), std::string::npos) << cpuGpu.output;
}

TEST_F(ParallelRenderTest, RenderingIntoAFolderAgainKeepsOneRunsFrames) {
  const Store& s = store("puget");
  const auto out = scratch() / "puget" / "again";
  std::filesystem::create_directories(out);
  std::ofstream(out / "notes.txt") << "the user's\n";
  std::ofstream(out / "frame-12.png") << "not one of ours (two digits)\n";
  const std::string base =
      kRender + " " + quote(s.path) + " --path turn --size 160x128 --gl osmesa -o " + quote(out.string());
  const auto first = runCommand(base + " --frames 4");
  ASSERT_EQ(first.exitCode, 0) << first.output;
  ASSERT_TRUE(std::filesystem::exists(out / "frame-0003.png"));
  const auto second = runCommand(base + " --frames 2");
  ASSERT_EQ(second.exitCode, 0) << second.output;
  EXPECT_NE(second.output.find("removed 4 frame(s) of an earlier run"), std::string::npos) << second.output;
  EXPECT_TRUE(std::filesystem::exists(out / "frame-0001.png"));
  EXPECT_FALSE(std::filesystem::exists(out / "frame-0002.png")) << "a frame of the first run beside the second's";
  EXPECT_FALSE(std::filesystem::exists(out / "frame-0003.png"));
  EXPECT_TRUE(std::filesystem::exists(out / "notes.txt"));
  EXPECT_TRUE(std::filesystem::exists(out / "frame-12.png"));
  // Comparing a folder with itself would replace the reference: refused.
  const auto self = runCommand(base + " --frames 2 --compare-to " + quote(out.string()));
  EXPECT_EQ(self.exitCode, 1) << self.output;
  EXPECT_NE(self.output.find("is the output folder"), std::string::npos) << self.output;
  EXPECT_TRUE(std::filesystem::exists(out / "frame-0001.png"));
}

// SIGTERM ends a run without leaving the statistics or a frame half-written:
// the partial files are removed and said so. (Under mpirun each rank does
// the same when the signal reaches it, but mpirun may SIGKILL the others as
// soon as one rank has exited, so there it is not something a test can hold.)
TEST_F(ParallelRenderTest, SigtermRemovesThePartialOutputsOfARun) {
  const Store& s = store("puget");
  const auto out = scratch() / "puget" / "term";
  std::filesystem::create_directories(out);
  const std::string render = kRender + " " + quote(s.path) +
                             " --path turn --frames 100000 --size 160x128 --gl osmesa -o " + quote(out.string());
  // The statistics are written under a partial name from the first frame on.
  const auto script = out.parent_path() / "term.sh";
  std::ofstream(script) << render << " &\npid=$!\ni=0\nwhile ! ls " << quote(out.string())
                        << "/stats.jsonl.partial-* >/dev/null 2>&1 && [ $i -lt 600 ]; do sleep 0.05; i=$((i+1)); "
                           "done\nls "
                        << quote(out.string()) << "/stats.jsonl.partial-* >/dev/null 2>&1 && echo started\n"
                        << "sleep 0.5\nkill -TERM $pid\nwait $pid\necho rc=$?\n";
  const auto r = runCommand("sh " + quote(script.string()));
  ASSERT_NE(r.output.find("started"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("rc=143"), std::string::npos) << r.output;
  EXPECT_NE(
      r.output.find("parterra-render: interrupted (Terminated): removed " + out.string() + "/stats.jsonl.partial-"),
      std::string::npos)
      << r.output;
  for (const auto& entry : std::filesystem::directory_iterator(out)) {
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
    EXPECT_NE(entry.path().filename().string(), ".parterra.lock") << "the lock goes with the run";
  }
}

// Sort-last's ranges over tiles cut into parts: each tile's parts over the
// ranks cover it exactly once, in order, whatever the ranges; with one part
// a tile every tile goes whole to one rank. A part's triangles (and a
// substitute's rows) are its run of the count, so the ranks' runs add up.
TEST(ParallelRendererShare, SortLastRangesCutTilesIntoPartsThatCoverEachTileOnce) {
  terrain::RenderingSet set;
  for (int i = 0; i < 7; ++i) {
    terrain::RenderTile t;
    t.key = terrain::TileKey{3, i, 0};
    t.triangles = 100 + i;
    set.tiles.push_back(t);
  }
  parallel::FrameHeader h;
  h.mode = parallel::Mode::SortLast;
  h.ranges = {0.0, 0.3, 0.5, 0.52, 1.0}; // the third range is narrower than a tile
  for (const int parts : {1, 16, 64}) {
    std::map<int, std::vector<terrain::RenderTile::Part>> perTile; // x: the tile's parts, in rank order
    for (int rank = 0; rank < 4; ++rank) {
      const std::vector<terrain::RenderTile> mine = parallel::shareOf(set, h, rank, parts);
      if (parts > 1) { // whole tiles round the narrow range away
        EXPECT_FALSE(mine.empty()) << parts << " parts: rank " << rank;
      }
      for (const terrain::RenderTile& t : mine) {
        EXPECT_EQ(t.part.of, parts);
        EXPECT_LT(t.part.begin, t.part.end) << "no empty part";
        perTile[t.key.x].push_back(t.part);
      }
    }
    ASSERT_EQ(perTile.size(), set.tiles.size()) << parts << " parts";
    int cut = 0;
    for (const auto& [x, ps] : perTile) {
      EXPECT_EQ(ps.front().begin, 0) << "tile " << x;
      EXPECT_EQ(ps.back().end, parts) << "tile " << x;
      for (std::size_t k = 1; k < ps.size(); ++k) {
        EXPECT_EQ(ps[k].begin, ps[k - 1].end) << "tile " << x << ": parts meet";
      }
      for (const std::int64_t count : {std::int64_t{37}, std::int64_t{2}, std::int64_t{0}}) {
        std::int64_t drawn = 0;
        for (const terrain::RenderTile::Part& p : ps) {
          EXPECT_LE(p.first(count), p.last(count));
          drawn += p.last(count) - p.first(count);
        }
        EXPECT_EQ(drawn, count) << "tile " << x << ": each triangle once";
      }
      cut += ps.size() > 1 ? 1 : 0;
    }
    if (parts == 1) {
      EXPECT_EQ(cut, 0) << "whole tiles";
    } else {
      EXPECT_GE(cut, 2) << parts << " parts: the bounds at 0.3 and 0.52 fall inside tiles";
    }
  }
}

// Every balancer moves the splits, never the image: sort-first equals the
// single rank bit for bit, sort-last up to depth ties, and the bounds each
// frame records partition the axis with no empty share.
class ParallelBalancerTest : public ParallelRenderTest {};

TEST_P(ParallelBalancerTest, MovesTheSplitsButNotTheImage) {
  const auto& [balancer, ranks] = GetParam();
  const Store& s = store("n49");
  for (const std::string mode : {"sort-first", "sort-last"}) {
    const std::string out =
        (scratch() / "n49" / ("balancer-" + balancer + "-" + mode + "-" + std::to_string(ranks))).string();
    const RunResult r = runParallel(s, ranks, "--mode " + mode + " --balancer " + balancer, out, s.reference);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    expectOneSetPerFrame(r, ranks, 3);
    for (const auto& line : r.lines) {
      EXPECT_EQ(line["balancer"], balancer);
      EXPECT_GE(line["render_ms"].get<double>(), 0.0);
      if (line["rank"] != 0) {
        continue;
      }
      const double share = line["differing_share"].get<double>();
      if (mode == "sort-first") {
        EXPECT_EQ(share, 0.0) << balancer << " frame " << line["frame"];
      } else {
        EXPECT_LE(share, 0.001) << balancer << " frame " << line["frame"];
      }
      const auto bounds = line["bounds"].get<std::vector<double>>();
      ASSERT_EQ(bounds.size(), std::size_t(ranks) + 1);
      EXPECT_EQ(bounds.front(), 0.0);
      EXPECT_EQ(bounds.back(), mode == "sort-first" ? 320.0 : 1.0);
      for (int k = 0; k < ranks; ++k) {
        EXPECT_LT(bounds[std::size_t(k)], bounds[std::size_t(k) + 1]) << "rank " << k << " has no share";
      }
      EXPECT_GE(line["imbalance"].get<double>(), 1.0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(BalancersAndRanks, ParallelBalancerTest,
                         ::testing::Combine(::testing::Values("time-based", "lod-aware", "cache-aware"),
                                            ::testing::Values(2, 3)),
                         [](const auto& p) {
                           std::string name = std::get<0>(p.param) + "_" + std::to_string(std::get<1>(p.param));
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name + "ranks";
                         });

class ParallelBalancingTest : public ParallelRenderTest {};

TEST_F(ParallelBalancingTest, ASlowRankGetsANarrowerStripFromTheTimeBasedBalancer) {
  const Store& s = store("n49");
  const std::string out = (scratch() / "n49" / "slowdown").string();
  const auto c = runCommand(mpirun(2) + kRender + " " + quote(s.path) +
                            " --path turn --frames 8 --size 320x256 --complete --every 0 --mode sort-first"
                            " --balancer time-based --slowdown 1:4 -o " +
                            quote(out));
  ASSERT_EQ(c.exitCode, 0) << c.output;
  std::ifstream in(out + "/stats.jsonl");
  std::vector<nlohmann::json> lines;
  for (std::string line; std::getline(in, line);) {
    lines.push_back(nlohmann::json::parse(line));
  }
  ASSERT_EQ(lines.size(), 16u);
  EXPECT_EQ(lines[1]["slowdown"], 4.0);
  const auto bounds = lines[14]["bounds"].get<std::vector<double>>(); // rank 0's line of the last frame
  ASSERT_EQ(bounds.size(), 3u);
  EXPECT_LT(bounds[2] - bounds[1], 0.6 * (bounds[1] - bounds[0])) << "rank 1 draws 4x as slowly";
}

TEST_F(ParallelBalancingTest, RankColoursTintEachRanksShare) {
  const Store& s = store("n49");
  const std::string out = (scratch() / "n49" / "rank-colours").string();
  const RunResult r = runParallel(s, 2, "--mode sort-last --rank-colours", out, s.reference);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  ASSERT_FALSE(r.lines.empty());
  EXPECT_GT(r.lines[0]["differing_share"].get<double>(), 0.3) << "the terrain is tinted";
  EXPECT_TRUE(std::filesystem::exists(out + "/frame-0000.png"));
}

// Rank 0 costs the rendering set by what the ranks' adaptive meshes draw:
// every rank reports the mesh counts of the tiles it loaded, so from the
// second frame of a still camera rank 0's price of the set is exactly the
// triangles the ranks drew together, and lod-aware splits them evenly.
TEST_F(ParallelBalancingTest, RankZeroCostsTheSetByWhatEveryRanksMeshesDraw) {
  const Store& s = store("n49");
  const std::filesystem::path dir = scratch() / "n49" / "mesh-counts";
  std::filesystem::create_directories(dir);
  const std::string still = (dir / "still.toml").string();
  {
    std::ofstream f(still);
    for (int k = 0; k < 4; ++k) {
      f << "[[keyframe]]\neye = { u = 0.1, v = 0.1, h = 0.6, m = 300 }\ntarget = { u = 0.5, v = 0.5, h = 0.2 }\n";
    }
  }
  auto run = [&](int ranks, const std::string& args, const std::string& name) {
    const std::string out = (dir / name).string();
    const auto c =
        runCommand((ranks > 1 ? mpirun(ranks) : std::string()) + kRender + " " + quote(s.path) + " --path " +
                   quote(still) + " --frames 4 --size 320x256 --complete --every 0 " + args + " -o " + quote(out));
    EXPECT_EQ(c.exitCode, 0) << c.output;
    std::vector<nlohmann::json> lines;
    std::ifstream in(out + "/stats.jsonl");
    for (std::string line; std::getline(in, line);) {
      lines.push_back(nlohmann::json::parse(line));
    }
    return lines;
  };
  const auto single = run(1, "", "single");
  ASSERT_EQ(single.size(), 4u);
  // The model alone: with measured costs the split follows the ranks' times, not the triangles.
  const auto lines =
      run(3, "--mode sort-last --balancer lod-aware --fill-weight 0 --measured-costs false", "sort-last");
  ASSERT_EQ(lines.size(), 12u);
  for (int f = 1; f < 4; ++f) {
    std::int64_t drawn = 0, most = 0;
    for (int k = 0; k < 3; ++k) {
      const auto t = lines[std::size_t(3) * std::size_t(f) + std::size_t(k)]["triangles"].get<std::int64_t>();
      drawn += t;
      most = std::max(most, t);
    }
    const auto& rank0 = lines[std::size_t(3) * std::size_t(f)];
    EXPECT_EQ(rank0["set_triangles"].get<std::int64_t>(), drawn) << "frame " << f;
    EXPECT_EQ(drawn, single[std::size_t(f)]["triangles"].get<std::int64_t>()) << "frame " << f;
    EXPECT_LT(double(most), 1.15 * double(drawn) / 3) << "frame " << f << ": lod-aware splits the triangles evenly";
  }
  // Tiles in parts (the default, 16 a tile): a range may end inside a tile,
  // so the split is even to a part of a tile, the tiles cut between two ranks
  // count on both, and every triangle is still drawn once.
  const auto whole = run(
      3, "--mode sort-last --balancer lod-aware --fill-weight 0 --measured-costs false --tile-parts 1", "whole-tiles");
  ASSERT_EQ(whole.size(), 12u);
  for (int f = 1; f < 4; ++f) {
    std::int64_t drawn = 0, most = 0, tilesInParts = 0, wholeTiles = 0;
    for (int k = 0; k < 3; ++k) {
      const auto& line = lines[std::size_t(3) * std::size_t(f) + std::size_t(k)];
      drawn += line["triangles"].get<std::int64_t>();
      most = std::max(most, line["triangles"].get<std::int64_t>());
      tilesInParts += line["tiles"].get<std::int64_t>();
      wholeTiles += whole[std::size_t(3) * std::size_t(f) + std::size_t(k)]["tiles"].get<std::int64_t>();
    }
    EXPECT_LT(double(most), 1.02 * double(drawn) / 3) << "frame " << f;
    EXPECT_GT(tilesInParts, wholeTiles) << "frame " << f << ": some tile is drawn by two ranks";
  }
}

// fill = "fragments": every rank counts what each tile it drew filled and
// reports it; rank 0 prices the next split with it. The frames stay those
// of one rank (sort-first bit for bit), whatever the split.
TEST_F(ParallelBalancingTest, MeasuredFillReportsEachRanksFragmentsAndDrawsTheSameFrames) {
  const Store& s = store("n49");
  for (const std::string mode : {"sort-first", "sort-last"}) {
    const std::string out = (scratch() / "n49" / ("fill-fragments-" + mode)).string();
    const RunResult r =
        runParallel(s, 3, "--mode " + mode + " --balancer lod-aware --fill fragments", out, s.reference);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    expectOneSetPerFrame(r, 3, 3);
    for (const auto& line : r.lines) {
      ASSERT_TRUE(line.contains("fragments")) << mode << ": rank " << line["rank"];
      EXPECT_GT(line["fragments"].get<std::int64_t>(), 0) << mode << ": rank " << line["rank"] << " drew terrain";
      if (line["rank"] == 0) {
        EXPECT_LE(line["differing_share"].get<double>(), mode == "sort-first" ? 0.0 : 0.001)
            << mode << " frame " << line["frame"];
      }
    }
  }
  // Without it nothing is measured.
  const std::string out = (scratch() / "n49" / "fill-footprint").string();
  const RunResult r = runParallel(s, 3, "--mode sort-last --balancer lod-aware", out, s.reference);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_FALSE(r.lines.front().contains("fragments"));
}

class ParallelCompositorTest : public ParallelRenderTest {};

TEST_P(ParallelCompositorTest, EveryCompositorGivesTheSameImage) {
  const auto& [name, ranks] = GetParam();
  const Store& s = store(name);
  const std::string base = (scratch() / name / ("compositor-ds-" + std::to_string(ranks))).string();
  const RunResult ds = runParallel(s, ranks, "--mode sort-last --compositor direct-send", base, s.reference);
  ASSERT_EQ(ds.exitCode, 0) << ds.output;
  for (const std::string c : {"serial", "binary-swap", "radix-k", "auto"}) {
    const std::string out = (scratch() / name / ("compositor-" + c + "-" + std::to_string(ranks))).string();
    const RunResult r = runParallel(s, ranks, "--mode sort-last --compositor " + c, out, base);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    std::set<std::string> used;
    for (const auto& line : r.lines) {
      if (line["rank"] == 0) {
        used.insert(line["compositor"].get<std::string>());
      }
    }
    // A fixed compositor composites every frame; auto measures each of the
    // four once in its first frames before it settles on one (three here).
    EXPECT_EQ(used.size(), c == "auto" ? 3u : 1u) << c;
    for (const auto& line : r.lines) {
      if (line["rank"] == 0) {
        EXPECT_EQ(line["differing_share"].get<double>(), 0.0) << c << " frame " << line["frame"];
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(OddAndEvenRanks, ParallelCompositorTest,
                         ::testing::Combine(::testing::Values("n49"), ::testing::Values(3, 4)),
                         [](const auto& p) { return std::to_string(std::get<1>(p.param)) + "ranks"; });

// Hybrid under mpirun: G = N is sort-first (bit for bit), fewer groups
// composite by depth within each strip (depth ties aside, as sort-last).
class ParallelHybridTest : public RealDataTest,
                           public ::testing::WithParamInterface<std::tuple<std::string, int, int>> {};

TEST_P(ParallelHybridTest, GroupsCompositeTheirStripsIntoTheSingleRanksFrame) {
  const auto& [name, ranks, groups] = GetParam();
  const Store& s = store(name);
  const std::string out =
      (scratch() / name / ("hybrid-" + std::to_string(ranks) + "x" + std::to_string(groups))).string();
  const RunResult r = runParallel(s, ranks, "--mode hybrid --groups " + std::to_string(groups), out, s.reference);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  expectOneSetPerFrame(r, ranks, 3);
  for (const auto& line : r.lines) {
    if (line["rank"] == 0) {
      const double differing = line["differing_share"].get<double>();
      if (groups == ranks) {
        EXPECT_EQ(differing, 0.0) << "frame " << line["frame"] << "\n" << r.output;
      } else {
        EXPECT_LE(differing, 0.001) << "frame " << line["frame"] << "\n" << r.output;
      }
      EXPECT_EQ(line["bounds"].size(), std::size_t(groups + 1 + ranks + groups)) << line.dump();
    }
    EXPECT_EQ(line["missing"], 0);
  }
}

INSTANTIATE_TEST_SUITE_P(StoresRanksAndGroups, ParallelHybridTest,
                         ::testing::Values(std::tuple{"n49", 3, 3}, std::tuple{"n49", 4, 2}, std::tuple{"puget", 6, 3},
                                           std::tuple{"puget", 3, 1}),
                         [](const auto& p) {
                           return std::get<0>(p.param) + "_" + std::to_string(std::get<1>(p.param)) + "ranks_" +
                                  std::to_string(std::get<2>(p.param)) + "groups";
                         });

// The scaling model on a real trace: a one-rank run records its sets, the
// model predicts every configuration from it, and checks itself against a
// real run of the same frames. (Parallel in its name: the sanitizer pass
// checks runs under mpirun for everything but leaks, .ci/sanitizers.sh.)
class ParallelScalingTest : public RealDataTest {};

TEST_F(ParallelScalingTest, TheModelPredictsFromAOneRankTraceAndChecksItselfAgainstRealRuns) {
  const Store& s = store("n49");
  const std::string trace = (scratch() / "n49" / "scaling-trace").string();
  const std::string run = (scratch() / "n49" / "scaling-sort-first-3").string();
  const std::string frames = " --path turn --frames 4 --size 320x256 --threshold 1 --complete --every 0 -o ";
  auto c =
      runCommand(mpirun(1) + kRender + " " + quote(s.path) + frames + quote(trace) + " --mode sort-last --record-set");
  ASSERT_EQ(c.exitCode, 0) << c.output;
  c = runCommand(mpirun(3) + kRender + " " + quote(s.path) + frames + quote(run) + " --mode sort-first");
  ASSERT_EQ(c.exitCode, 0) << c.output;
  // Every line of the trace's rank 0 holds the set: [key, x0, x1, triangles, bytes, pixels].
  std::ifstream in(trace + "/stats.jsonl");
  int lines = 0;
  for (std::string line; std::getline(in, line); ++lines) {
    const auto j = nlohmann::json::parse(line);
    ASSERT_TRUE(j.contains("set_tiles")) << line.substr(0, 200);
    ASSERT_FALSE(j["set_tiles"].empty());
    EXPECT_EQ(j["set_tiles"][0].size(), 6u);
  }
  EXPECT_EQ(lines, 4);
  const std::string predict = PARTERRA_PREDICT_EXE;
  const auto table = runCommand(predict + " " + quote(trace) + " --ranks 1,2,6,64");
  ASSERT_EQ(table.exitCode, 0) << table.output;
  for (const char* row : {"| sort-first |", "| sort-last radix-k |", "| hybrid 2/group direct-send |",
                          "| sort-last, drawing only |", "| **best** |"}) {
    EXPECT_NE(table.output.find(row), std::string::npos) << row << "\n" << table.output;
  }
  const auto checked = runCommand(predict + " " + quote(trace) + " --validate " + quote(run));
  ASSERT_EQ(checked.exitCode, 0) << checked.output;
  EXPECT_NE(checked.output.find("| scaling-sort-first-3 | 3 | sort-first 3 |"), std::string::npos) << checked.output;
  EXPECT_NE(checked.output.find("largest error:"), std::string::npos) << checked.output;
  EXPECT_NE(checked.output.find("| measured virtual (ms) |"), std::string::npos) << checked.output;
  // Against a run on a network (cluster-1gbit.sh), its wall clock: the
  // median of rank 0's frame_ms over frames 1-3 (frame 0 compiles shaders).
  std::vector<double> wall;
  std::ifstream runStats(run + "/stats.jsonl");
  for (std::string line; std::getline(runStats, line);) {
    const auto j = nlohmann::json::parse(line);
    if (j["rank"] == 0 && j["frame"].get<int>() > 0) {
      wall.push_back(j["frame_ms"].get<double>());
    }
  }
  ASSERT_EQ(wall.size(), 3u);
  std::sort(wall.begin(), wall.end());
  char expected[64];
  std::snprintf(expected, sizeof expected, "| sort-first 3 | %.1f |", wall[1]);
  const auto onWall = runCommand(predict + " " + quote(trace) + " --measured wall --validate " + quote(run));
  ASSERT_EQ(onWall.exitCode, 0) << onWall.output;
  EXPECT_NE(onWall.output.find("| measured wall (ms) |"), std::string::npos) << onWall.output;
  EXPECT_NE(onWall.output.find(expected), std::string::npos) << expected << "\n" << onWall.output;
  const auto badMeasure = runCommand(predict + " " + quote(trace) + " --measured cpu --validate " + quote(run));
  EXPECT_NE(badMeasure.exitCode, 0);
  EXPECT_NE(badMeasure.output.find("--measured"), std::string::npos) << badMeasure.output;
  // Another flight is no check of the model; a single-rank run records no set.
  const std::string other = (scratch() / "n49" / "scaling-other").string();
  c = runCommand(mpirun(2) + kRender + " " + quote(s.path) +
                 " --path zoom --frames 4 --size 320x256 --threshold 1 --complete --every 0 -o " + quote(other) +
                 " --mode sort-first");
  ASSERT_EQ(c.exitCode, 0) << c.output;
  const auto refused = runCommand(predict + " " + quote(trace) + " --validate " + quote(other));
  EXPECT_NE(refused.exitCode, 0);
  EXPECT_NE(refused.output.find("flew other frames than the trace"), std::string::npos) << refused.output;
  const auto noTrace = runCommand(predict + " " + quote(run));
  EXPECT_NE(noTrace.exitCode, 0);
  EXPECT_NE(noTrace.output.find("no set_tiles"), std::string::npos) << noTrace.output;
  const auto badList = runCommand(predict + " " + quote(trace) + " --ranks 2,,4");
  EXPECT_NE(badList.exitCode, 0);
  EXPECT_NE(badList.output.find("--ranks"), std::string::npos) << badList.output;
}

class ParallelFailureTest : public ParallelRenderTest {};

TEST_F(ParallelFailureTest, AConfigForAnotherRankCountIsRefusedBeforeRendering) {
  const Store& s = store("n49");
  const auto r = runCommand(mpirun(2) + kRender + " " + quote(s.path) + " --config " +
                            quote(std::string(PARTERRA_SOURCE_DIR) + "/configs/4-rank.sort-last.ds.toml") + " -o " +
                            quote((scratch() / "bad-config").string()));
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("4-rank.sort-last.ds.toml"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(scratch() / "bad-config" / "stats.jsonl"));
}

TEST_F(ParallelFailureTest, ARankThatCannotOpenTheStoreEndsTheRunNamingIt) {
  const Store& s = store("n49");
  // Rank 1 is given a store that does not exist.
  const std::string cmd =
      mpirun(3) + "sh -c 'if [ \"$OMPI_COMM_WORLD_RANK\" = 1 ]; then s=/nonexistent/store; else s=" + s.path +
      "; fi; exec " + kRender + " \"$s\" --mode sort-last -o " + (scratch() / "no-store").string() + "'";
  const auto r = runCommand(cmd);
  EXPECT_NE(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("rank 1: "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("/nonexistent/store"), std::string::npos) << r.output;
}

// Runs parterra-render on `ranks` ranks, rank 1 with `rankOne` in place of
// `others` in its command line (a node with a stale file, another store or a
// mistyped flag); returns the output, the exit code and the seconds it took.
struct Disagreement {
  parterra::test::CommandResult result;
  double seconds = 0;
};
Disagreement withRankOne(int ranks, const std::string& others, const std::string& rankOne, const std::string& out) {
  const std::string cmd = mpirun(ranks, "", 120) + "sh -c 'if [ \"$OMPI_COMM_WORLD_RANK\" = 1 ]; then a=\"" + rankOne +
                          "\"; else a=\"" + others + "\"; fi; exec " + kRender +
                          " $a --mode sort-last --frames 2 --size 320x256 -o " + out + "'";
  const auto start = std::chrono::steady_clock::now();
  Disagreement d;
  d.result = runCommand(cmd);
  d.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return d;
}

TEST_F(ParallelFailureTest, RanksWithAnotherSettingEndTheRunNamingTheRankAndTheKey) {
  const Store& s = store("n49");
  const std::string out = (scratch() / "disagree-setting").string();
  // A setting on one node only: another threshold, another GPU budget, another size.
  for (const auto& [others, rankOne, shown] :
       {std::tuple{"--threshold 1", "--threshold 2", "threshold = 2.0"},
        std::tuple{"--gpu-budget 1G", "--gpu-budget 256M", "gpu_budget = \"256M\""},
        std::tuple{"--codec lz4", "--codec zstd", "codec = \"zstd\""}}) {
    const auto d = withRankOne(3, s.path + " " + others, s.path + " " + rankOne, out);
    EXPECT_NE(d.result.exitCode, 0) << d.result.output;
    EXPECT_NE(d.result.output.find("the ranks disagree: rank 1's run configuration has '" + std::string(shown)),
              std::string::npos)
        << d.result.output;
    EXPECT_FALSE(std::filesystem::exists(out + "/stats.jsonl")) << "no frame from ranks that disagree";
    EXPECT_LT(d.seconds, 60.0) << d.result.output; // no hang (a liveness bound, not a timing)
  }
}

TEST_F(ParallelFailureTest, ARankWithAnotherStoreEndsTheRunNamingIt) {
  const std::string out = (scratch() / "disagree-store").string();
  const auto d = withRankOne(2, store("n49").path, store("puget").path, out);
  EXPECT_NE(d.result.exitCode, 0) << d.result.output;
  EXPECT_NE(d.result.output.find("the ranks disagree: rank 1's store has 'grid = 1025x1025"), std::string::npos)
      << d.result.output;
  EXPECT_FALSE(std::filesystem::exists(out + "/stats.jsonl"));
}

TEST_F(ParallelFailureTest, AnErrorInOneRanksArgumentsEndsEveryRankNamingIt) {
  const Store& s = store("n49");
  const std::string out = (scratch() / "rank-local-error").string();
  // A mistyped flag, a bad value, a configuration file missing on that node.
  for (const auto& [rankOne, shown] :
       {std::pair{"--bogus-flag", "rank 1: "}, std::pair{"--threshold nan", "rank 1: --threshold"},
        std::pair{"--config /nonexistent/run.toml", "rank 1: /nonexistent/run.toml"}}) {
    const auto d = withRankOne(3, s.path, s.path + " " + rankOne, out);
    EXPECT_NE(d.result.exitCode, 0) << rankOne << "\n" << d.result.output;
    EXPECT_NE(d.result.output.find(shown), std::string::npos) << rankOne << "\n" << d.result.output;
    EXPECT_LT(d.seconds, 60.0) << rankOne << "\n" << d.result.output; // ended, not hung
  }
}

TEST_F(ParallelFailureTest, ARankOutOfMemoryEndsTheRunNamingIt) {
  const Store& s = store("n49");
  // Rank 1 runs under an address-space limit that it meets somewhere between
  // its GL context, its loader threads and its first tiles: wherever it is,
  // the run ends with a message that names rank 1, never a crash or a hang.
  const std::string cmd = mpirun(2) + "sh -c 'if [ \"$OMPI_COMM_WORLD_RANK\" = 1 ]; then ulimit -v 400000; fi; exec " +
                          kRender + " " + s.path + " --mode sort-last --frames 4 --every 0 -o " +
                          (scratch() / "out-of-memory").string() + "'";
  const auto start = std::chrono::steady_clock::now();
  const auto r = runCommand(cmd);
  const auto seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_NE(r.exitCode, 0) << r.output;
  // Our message, or (when Mesa itself fails inside OSMesaCreateContextAttribs
  // on a failed allocation, which no caller can catch) mpirun's notice of rank 1.
  const bool named =
      r.output.find("rank 1: ") != std::string::npos || r.output.find("process rank 1 ") != std::string::npos;
  EXPECT_TRUE(named) << r.output;
  EXPECT_EQ(r.output.find("terminate called"), std::string::npos) << r.output;
  EXPECT_LT(seconds, 60.0) << r.output; // no hang (a liveness bound, not a timing)
}

// Past a file-size limit (ulimit -f) a write fails with EFBIG where it is
// checked (the tools ignore SIGXFSZ): the run ends with the message a full
// disk gets, naming the file, and leaves no partial file; never a death by
// signal (exit 153). Alone and under mpirun, at limits that stop the
// statistics, a frame or the run record.
TEST_F(ParallelFailureTest, PastAFileSizeLimitTheRunFailsSayingSoAndLeavesNoPartial) {
  const Store& s = store("n49");
  // Blocks of 512 bytes (dash): 2 stops the run record, 1000 the second
  // frame (about 600 KiB at 1280x1024). Under mpirun the limit is the ranks'
  // (mpirun's own shared-memory files need more).
  for (const auto& [ranks, blocks] : {std::pair{1, 2}, {1, 1000}, {3, 1000}, {2, 2}}) {
    const auto out = scratch() / ("file-size-" + std::to_string(ranks) + "-" + std::to_string(blocks));
    const std::string render = "sh -c 'ulimit -f " + std::to_string(blocks) + "; exec " + kRender + " " + s.path +
                               (ranks > 1 ? " --mode sort-last" : "") + " --frames 3 -o " + out.string() + "'";
    const auto r = runCommand((ranks > 1 ? mpirun(ranks) : std::string()) + render);
    const std::string what = std::to_string(ranks) + " ranks, ulimit -f " + std::to_string(blocks) + ": ";
    EXPECT_NE(r.exitCode, 0) << what << r.output;
    EXPECT_NE(r.output.find("File too large"), std::string::npos) << what << r.output;
    EXPECT_NE(r.output.find(out.string() + "/"), std::string::npos) << what << "names the file\n" << r.output;
    EXPECT_EQ(r.output.find("signal 25"), std::string::npos) << what << r.output;
    for (const auto& entry : std::filesystem::directory_iterator(out)) {
      const std::string name = entry.path().filename().string();
      EXPECT_EQ(name.find(".partial"), std::string::npos) << what << entry.path();
      EXPECT_NE(name, ".parterra.lock") << what << "the lock goes with the run";
    }
  }
}

// One run writes a folder at a time: a second run into a folder that
// another holds is refused before it writes, naming the holder; once the
// holder is gone the folder is free again.
TEST_F(ParallelFailureTest, ASecondRunIntoAFolderInUseIsRefusedNamingTheHolder) {
  const Store& s = store("n49");
  const auto out = scratch() / "in-use";
  std::filesystem::create_directories(out);
  {
    auto held = terrain::OutputLock::acquire((out / ".parterra.lock").string(), out.string());
    ASSERT_TRUE(held.ok()) << held.error();
    for (const int ranks : {1, 3}) {
      const auto r =
          runCommand((ranks > 1 ? mpirun(ranks) : std::string()) + kRender + " " + s.path +
                     (ranks > 1 ? " --mode sort-last" : "") + " --frames 2 --size 160x128 -o " + out.string());
      EXPECT_EQ(r.exitCode, 1) << r.output;
      EXPECT_NE(r.output.find(out.string() + ": in use by "), std::string::npos) << r.output;
      EXPECT_NE(r.output.find("(pid " + std::to_string(::getpid()) + ")"), std::string::npos) << r.output;
      EXPECT_FALSE(std::filesystem::exists(out / "stats.jsonl")) << ranks << " ranks wrote into a folder in use";
      EXPECT_FALSE(std::filesystem::exists(out / "run.json"));
    }
  }
  const auto r = runCommand(kRender + " " + s.path + " --frames 2 --size 160x128 -o " + out.string());
  EXPECT_EQ(r.exitCode, 0) << r.output;
  EXPECT_TRUE(std::filesystem::exists(out / "stats.jsonl"));
  EXPECT_FALSE(std::filesystem::exists(out / ".parterra.lock"));
}

// Frames never land in the store being read (`-o STORE`, or a folder in it):
// refused before anything is written, alone and at 3 ranks.
TEST_F(ParallelFailureTest, FramesIntoTheStoreBeingReadAreRefused) {
  const Store& s = store("n49");
  const auto copy = scratch() / "store-copy";
  std::filesystem::create_directories(scratch());
  std::filesystem::copy(s.path, copy, std::filesystem::copy_options::recursive);
  const auto before = std::distance(std::filesystem::directory_iterator(copy), {});
  for (const int ranks : {1, 3}) {
    for (const auto& out : {copy, copy / "frames"}) {
      const auto r =
          runCommand((ranks > 1 ? mpirun(ranks) : std::string()) + kRender + " " + copy.string() +
                     (ranks > 1 ? " --mode sort-last" : "") + " --frames 2 --size 160x128 -o " + out.string());
      EXPECT_EQ(r.exitCode, 1) << r.output;
      EXPECT_NE(r.output.find(out.string() + ": inside the store " + copy.string() + " being read"), std::string::npos)
          << r.output;
    }
  }
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(copy), {}), before);
}

// List options are checked item by item as scalars are: --thresholds takes
// finite pixel counts > 0 and no empty item (nan, -1, 0 and "" drew extra
// rows), and --slowdown no empty item ("1:2," was taken). Refused before
// anything is written.
TEST_F(ParallelFailureTest, ListOptionsAreCheckedItemByItem) {
  const Store& s = store("n49");
  const auto out = scratch() / "lists";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--thresholds nan", "'nan' is not a number of pixels"},
      {"--thresholds 1,inf", "'inf' is not a number of pixels"},
      {"--thresholds -1,0", "-1 is outside (0, 1e6] pixels"},
      {"--thresholds 0", "0 is outside (0, 1e6] pixels"},
      {"--thresholds ''", "\"\" has an empty item"},
      {"--thresholds 1,,2", "\"1,,2\" has an empty item"},
      {"--thresholds 1,", "\"1,\" has an empty item"},
      {"--thresholds 0.5,2x", "'2x' is not a number of pixels"},
      {"--slowdown 1:2,", "an empty item"},
      {"--slowdown ,1:2", "an empty item"},
  };
  for (const auto& [flag, message] : cases) {
    const auto r = runCommand(kRender + " " + s.path + " " + flag + " --frames 1 --size 64x64 -o " + out.string());
    EXPECT_EQ(r.exitCode, 1) << flag << ": " << r.output;
    EXPECT_NE(r.output.find("error: " + flag.substr(0, flag.find(' ')) + ": "), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << flag << ": " << r.output;
    EXPECT_FALSE(std::filesystem::exists(out)) << flag;
  }
}

// Options that do nothing under mpirun are refused or honoured once, never
// ignored or repeated by every rank: --print-path and --select-only print
// one copy (rank 0's), --thresholds (one rank's experiment) is refused for
// a parallel run, and --compare-to frames of another size are refused
// before anything is drawn.
TEST_F(ParallelFailureTest, OptionsOfOneRankAreRefusedOrHonouredOnceUnderMpirun) {
  const Store& s = store("n49");
  auto count = [](const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) {
      ++n;
    }
    return n;
  };
  for (const int ranks : {2, 3}) {
    const auto printed = runCommand(mpirun(ranks) + kRender + " " + s.path + " --print-path zoom");
    EXPECT_EQ(printed.exitCode, 0) << printed.output;
    EXPECT_EQ(count(printed.output, "name = 'zoom'"), 1u) << ranks << " ranks\n" << printed.output;
    const auto selected =
        runCommand(mpirun(ranks) + kRender + " " + s.path + " --select-only --frames 3 --mode sort-last");
    EXPECT_EQ(selected.exitCode, 0) << selected.output;
    EXPECT_EQ(count(selected.output, "median triangles per level"), 1u) << ranks << " ranks\n" << selected.output;
  }
  const auto out = scratch() / "one-rank-options";
  const auto thresholds =
      runCommand(mpirun(3) + kRender + " " + s.path + " --mode sort-last --thresholds 1,4 -o " + out.string());
  EXPECT_EQ(thresholds.exitCode, 1) << thresholds.output;
  EXPECT_NE(thresholds.output.find("--thresholds: speed against error renders on one rank"), std::string::npos)
      << thresholds.output;
  EXPECT_FALSE(std::filesystem::exists(out / "run.json"));
  // Reference frames of another size, alone and under mpirun.
  const auto reference = scratch() / "reference-320";
  ASSERT_EQ(runCommand(kRender + " " + s.path + " --frames 2 --size 320x256 -o " + reference.string()).exitCode, 0);
  for (const int ranks : {1, 3}) {
    const auto compared = runCommand((ranks > 1 ? mpirun(ranks) : std::string()) + kRender + " " + s.path +
                                     (ranks > 1 ? " --mode sort-last" : "") + " --frames 2 --size 160x128 -o " +
                                     out.string() + " --compare-to " + reference.string());
    EXPECT_EQ(compared.exitCode, 1) << compared.output;
    EXPECT_NE(compared.output.find("its frames are 320x256, this run's 160x128"), std::string::npos) << compared.output;
    EXPECT_FALSE(std::filesystem::exists(out / "run.json")) << ranks << " ranks drew before refusing";
  }
}

// --complete promises frames with every wanted tile: when the GPU or RAM
// budget cannot hold a frame's tiles (or a rank's share of them) the run
// fails naming the frame, the rank and the budget to raise (it wrote
// "reference" frames 57 % wrong, exit 0); at the least RAM budget the
// coarse levels are said to be read but not kept (not "could not be
// read"); with the budgets that fit, the same flight passes.
TEST_F(ParallelFailureTest, CompleteFramesThatDoNotFitTheBudgetsFailNamingTheBudget) {
  const Store& s = store("n49");
  const auto out = scratch() / "complete-budgets";
  for (const auto& [budget, named] :
       {std::pair{std::string("--gpu-budget 512K"), std::string("raise render.gpu_budget (--gpu-budget)")},
        {"--gpu-budget 600K", "raise render.gpu_budget (--gpu-budget)"},
        {"--ram-budget 64K", "raise render.ram_budget (--ram-budget)"}}) {
    const auto r =
        runCommand(kRender + " " + s.path + " --complete --frames 1 --size 320x256 " + budget + " -o " + out.string());
    EXPECT_EQ(r.exitCode, 1) << budget << "\n" << r.output;
    EXPECT_NE(r.output.find("(--complete): "), std::string::npos) << budget << "\n" << r.output;
    EXPECT_NE(r.output.find(named), std::string::npos) << budget << "\n" << r.output;
    EXPECT_FALSE(std::filesystem::exists(out / "stats.jsonl")) << budget;
  }
  // Under mpirun each rank's share settles alone: a rank whose share does
  // not fit ends every rank, naming itself (3 ranks, sort-last; 2, sort-first).
  for (const auto& [ranks, mode] : {std::pair{3, std::string("sort-last")}, {2, "sort-first"}}) {
    const auto r = runCommand(mpirun(ranks) + kRender + " " + s.path + " --mode " + mode +
                              " --complete --frames 1 --size 320x256 --gpu-budget 512K -o " + out.string());
    EXPECT_NE(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("error: rank "), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("frame 0 (--complete): "), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("raise render.gpu_budget (--gpu-budget)"), std::string::npos) << r.output;
  }
  const auto least =
      runCommand(kRender + " " + s.path + " --frames 1 --size 320x256 --ram-budget 64K -o " + out.string());
  EXPECT_NE(least.output.find("coarse tiles were read but not kept"), std::string::npos) << least.output;
  EXPECT_EQ(least.output.find("could not be read"), std::string::npos) << least.output;
  const auto fits = runCommand(kRender + " " + s.path + " --complete --frames 3 --size 320x256 -o " + out.string());
  EXPECT_EQ(fits.exitCode, 0) << fits.output;
}

TEST_F(ParallelFailureTest, AKilledRankEndsTheWholeRunWithoutAHang) {
  const Store& s = store("n49");
  const std::string out = (scratch() / "killed").string();
  // A long flight; rank 2 is killed once frames are being drawn. mpirun must
  // end every rank and say which one died (no rank left waiting).
  const std::string script = "set -u; " + mpirun(3) + kRender + " " + s.path +
                             " --mode sort-last --frames 100000 --size 320x256 --every 0 -o " + out + " > " + out +
                             ".log 2>&1 & job=$!; "
                             "for i in $(seq 100); do [ -s " +
                             out + ".log ] && grep -q 'frame 1/' " + out +
                             ".log && break; sleep 0.2; done; "
                             // This run's ranks only (other tests may fly the same store): the
                             // children of its mpirun, which is the child of its timeout.
                             "victim=$(pgrep -P \"$(pgrep -P $job | head -1)\" | sort -n | tail -1); "
                             "[ -n \"$victim\" ] || echo 'no rank found to kill'; "
                             "kill -9 $victim; start=$(date +%s); wait $job; rc=$?; end=$(date +%s); "
                             "cat " +
                             out + ".log; echo; echo \"rc=$rc seconds=$((end - start))\"";
  std::filesystem::create_directories(scratch());
  const std::string file = out + ".sh";
  std::ofstream(file) << script << "\n";
  const auto r = runCommand("bash " + quote(file));
  const auto at = r.output.find("rc=");
  ASSERT_NE(at, std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("rc=0"), std::string::npos) << r.output;
  const int seconds = std::stoi(r.output.substr(r.output.find("seconds=") + 8));
  EXPECT_LE(seconds, 10) << r.output;
  EXPECT_NE(r.output.find("signal 9"), std::string::npos) << r.output;
}

} // namespace
