// The parallel frame in-process: every rank's stages (RankFrame) and rank
// 0's coordination (FrameCoordinator) on InProcessCluster threads, over a
// CPU rank renderer (CpuRankRenderer.h) that selects from the Puget Sound
// store's real tile table. Composited frames equal the one-rank frame pixel
// for pixel in every mode, at odd and even rank counts, with every
// compositor, ROI and codec; every rank's statistics reach rank 0; the
// balancers split from the reports; a rank's failure ends the frame with
// its message.

#include "CpuRankRenderer.h"
#include "TestSupport.h"

#include <parallel/Codec.h>
#include <parallel/InProcessCluster.h>
#include <parallel/render/ParallelRenderer.h>

#include <datatools/Tiler.h>

#include <terrain/CameraPath.h>
#include <terrain/TileStore.h>

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unistd.h>
#include <vector>

namespace {

using parterra::test::CpuRankRenderer;

constexpr int kWidth = 320, kHeight = 256, kFrames = 4;

// The Puget Sound store, tiled once per test process and removed at its exit.
struct Fixture {
  Fixture() = default;
  Fixture(const Fixture&) = delete;
  Fixture& operator=(const Fixture&) = delete;
  ~Fixture() {
    std::error_code ec;
    if (!dir.empty()) {
      std::filesystem::remove_all(dir, ec);
    }
  }
  std::filesystem::path dir;
  std::unique_ptr<terrain::TileStore> store;
  std::optional<terrain::TileTable> table;
  std::optional<terrain::CameraPath> path;
};

const Fixture* fixture() {
  static std::once_flag once;
  static Fixture f;
  std::call_once(once, [] {
    const auto input = parterra::test::dataDir() / "puget_sound/ps_height_1k.png";
    if (!std::filesystem::exists(input)) {
      return;
    }
    const auto dir = std::filesystem::temp_directory_path() / ("parterra-rankframe-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    f.dir = dir;
    datatools::TilerOptions options;
    options.source.spacing = 160;
    options.source.heightScale = 0.1;
    auto built = datatools::buildStore({input.string()}, (dir / "store").string(), options, {});
    if (!built) {
      ADD_FAILURE() << built.error();
      return;
    }
    auto store = terrain::TileStore::open((dir / "store").string());
    if (!store) {
      ADD_FAILURE() << store.error();
      return;
    }
    f.store = std::make_unique<terrain::TileStore>(std::move(*store));
    f.table.emplace(terrain::TileTable::fromStore(*f.store));
    auto path = terrain::CameraPath::load("turn", f.store->manifest(),
                                          [&](double c, double r) { return f.store->heightAt(c, r); });
    if (!path) {
      ADD_FAILURE() << path.error();
      return;
    }
    f.path.emplace(std::move(*path));
  });
  return f.path ? &f : nullptr;
}

// The fixture, or the test skipped (failed in CI) without the real data.
// NOLINTBEGIN(bugprone-macro-parentheses): `f` names a declaration
#define REQUIRE_FIXTURE(f)                                                                                             \
  PARTERRA_REQUIRE_DATA(puget, "puget_sound/ps_height_1k.png");                                                        \
  const Fixture* f = fixture();                                                                                        \
  ASSERT_NE(f, nullptr) << "the Puget Sound fixture could not be built from " << puget
// NOLINTEND(bugprone-macro-parentheses)

terrain::Camera cameraAt(const Fixture& f, int frame) {
  return f.path->at(double(frame) / (kFrames - 1), kWidth, kHeight);
}

// The frame one rank draws alone: the whole set into the whole viewport.
terrain::Image oneRankFrame(const Fixture& f, int frame) {
  CpuRankRenderer r(*f.table, kWidth, kHeight);
  const terrain::Camera camera = cameraAt(f, frame);
  const terrain::RenderingSet set = r.select(camera);
  const terrain::ScreenRect full{0, 0, kWidth, kHeight};
  r.clear(full);
  r.draw(camera, set.tiles, full, {});
  return r.readBack(full, false);
}

parallel::FrameOptions configFor(parallel::Mode mode) {
  parallel::FrameOptions c;
  c.mode = mode;
  c.width = kWidth;
  c.height = kHeight;
  return c;
}

struct Flown {
  std::vector<terrain::Image> frames;                  // rank 0's
  std::vector<std::vector<parallel::RankStats>> stats; // rank 0's collection, per frame
  std::vector<std::string> errors;                     // per rank: the first error
  bool aborted = false;                                // a rank failed and ended the run (as the tools do)
};

// Flies kFrames frames of the Turn on `ranks` in-process ranks.
Flown fly(const Fixture& f, int ranks, const parallel::FrameOptions& config,
          const std::function<void(int rank, CpuRankRenderer&)>& setUp = {}) {
  Flown out;
  out.errors.resize(std::size_t(ranks));
  std::mutex m;
  auto failed = [&](parallel::Communicator& comm, const std::string& error) {
    {
      std::lock_guard lock(m);
      out.errors[std::size_t(comm.rank())] = error;
    }
    comm.abort(1);
  };
  try {
    parallel::InProcessCluster::run(ranks, [&](parallel::Communicator& comm) {
      CpuRankRenderer renderer(*f.table, kWidth, kHeight);
      if (setUp) {
        setUp(comm.rank(), renderer);
      }
      auto flight = parallel::ParallelRenderer::create(comm, renderer, config);
      if (!flight) {
        failed(comm, flight.error());
      }
      for (int frame = 0; frame < kFrames; ++frame) {
        bool stop = false;
        auto drawn = (*flight)->renderFrame((*flight)->header(frame, cameraAt(f, frame)), stop);
        if (!drawn) {
          failed(comm, drawn.error());
        }
        if (comm.rank() == 0) {
          out.frames.push_back(std::move(drawn->image));
          out.stats.push_back(std::move(drawn->ranks));
        }
      }
      if (comm.rank() == 0) {
        (*flight)->stop();
      } else {
        bool stop = false;
        const auto last = (*flight)->renderFrame({}, stop);
        if (!last || !stop) {
          failed(comm, "no stop after the last frame");
        }
      }
    });
  } catch (const parallel::ClusterAborted&) {
    out.aborted = true;
  }
  return out;
}

void expectOneRanksFrames(const Fixture& f, const Flown& flown, const std::string& what) {
  for (const std::string& e : flown.errors) {
    ASSERT_TRUE(e.empty()) << what << ": " << e;
  }
  ASSERT_FALSE(flown.aborted) << what;
  ASSERT_EQ(flown.frames.size(), std::size_t(kFrames)) << what;
  for (int frame = 0; frame < kFrames; ++frame) {
    const terrain::Image reference = oneRankFrame(f, frame);
    const terrain::Image& got = flown.frames[std::size_t(frame)];
    ASSERT_EQ(got.width, kWidth) << what;
    ASSERT_EQ(got.height, kHeight) << what;
    const terrain::ImageError e = terrain::imageError(got, reference);
    EXPECT_EQ(e.differing, 0u) << what << ", frame " << frame << ": " << e.differing << " pixels differ";
  }
}

class RankFrameAtRanks : public ::testing::TestWithParam<int> {};

TEST_P(RankFrameAtRanks, SortFirstStripsJoinIntoTheOneRankFrame) {
  REQUIRE_FIXTURE(f);
  const int ranks = GetParam();
  expectOneRanksFrames(*f, fly(*f, ranks, configFor(parallel::Mode::SortFirst)),
                       "sort-first on " + std::to_string(ranks));
}

TEST_P(RankFrameAtRanks, SortLastRangesCompositeIntoTheOneRankFrameWithEveryCompositor) {
  REQUIRE_FIXTURE(f);
  const int ranks = GetParam();
  for (const char* compositor : {"serial", "direct-send", "binary-swap", "auto"}) {
    parallel::FrameOptions c = configFor(parallel::Mode::SortLast);
    if (std::string_view(compositor) != "auto") {
      c.compositor = parallel::parseCompositor(compositor).value();
    }
    expectOneRanksFrames(*f, fly(*f, ranks, c), std::string(compositor) + " on " + std::to_string(ranks));
  }
}

TEST_P(RankFrameAtRanks, RoiAndEveryLosslessCodecKeepTheFrame) {
  REQUIRE_FIXTURE(f);
  const int ranks = GetParam();
  for (const char* codec : {"rle64", "lz4", "zstd", "auto"}) {
    for (const parallel::Mode mode : {parallel::Mode::SortFirst, parallel::Mode::SortLast}) {
      parallel::FrameOptions c = configFor(mode);
      c.roi = true;
      if (std::string_view(codec) == "auto") {
        c.codec.reset();
      } else {
        c.codec = parallel::codecByName(codec).value();
      }
      const Flown flown = fly(*f, ranks, c);
      expectOneRanksFrames(*f, flown, std::string(codec) + " with ROI, " + std::string(parallel::modeName(mode)));
      if (mode == parallel::Mode::SortLast && ranks > 1 && !flown.stats.empty()) {
        // Detection ran: some rank read back less than its window.
        std::int64_t least = std::int64_t(kWidth) * kHeight;
        for (const parallel::RankStats& s : flown.stats.back()) {
          least = std::min(least, s.composite.roiPixels);
          EXPECT_GE(s.composite.roiRegions, 0);
        }
        EXPECT_LT(least, std::int64_t(kWidth) * kHeight) << codec;
      }
    }
  }
}

TEST_P(RankFrameAtRanks, EveryRanksStatisticsReachRankZeroInRankOrder) {
  REQUIRE_FIXTURE(f);
  const int ranks = GetParam();
  const Flown flown = fly(*f, ranks, configFor(parallel::Mode::SortLast));
  ASSERT_EQ(flown.stats.size(), std::size_t(kFrames));
  for (int frame = 0; frame < kFrames; ++frame) {
    const auto& all = flown.stats[std::size_t(frame)];
    ASSERT_EQ(all.size(), std::size_t(ranks));
    std::int64_t drawn = 0;
    for (int k = 0; k < ranks; ++k) {
      const parallel::RankStats& s = all[std::size_t(k)];
      EXPECT_EQ(s.frame.rank, k);
      EXPECT_EQ(s.frame.frame, frame);
      EXPECT_EQ(s.frame.setHash, all.front().frame.setHash) << "every rank selects the same set";
      EXPECT_EQ(s.balance.balancer, "static");
      EXPECT_FALSE(s.composite.tracedMs.empty());
      drawn += s.frame.triangles;
    }
    // The ranges cover the set: the ranks' triangles add up to the set's.
    EXPECT_EQ(drawn, all.front().frame.setTriangles) << "frame " << frame;
    const parallel::RankStats& head = all.front();
    EXPECT_EQ(head.balance.bounds.size(), std::size_t(ranks) + 1);
    EXPECT_GT(head.composite.virtualFrameMs, 0.0);
    EXPECT_GE(head.balance.imbalance, 1.0);
    // One statistics line per rank, with the layers' fields.
    const std::string line = parallel::statsLine(head, {{"psnr", 99.0}});
    for (const char* key : {"\"select_ms\"", "\"composite_ms\"", "\"compositor\"", "\"balancer\"", "\"bounds\"",
                            "\"virtual_frame_ms\"", "\"traced_ms\"", "\"set_hash\"", "\"psnr\""}) {
      EXPECT_NE(line.find(key), std::string::npos) << key << " in " << line;
    }
  }
}

TEST_P(RankFrameAtRanks, BalancersSplitFromTheRanksReports) {
  REQUIRE_FIXTURE(f);
  const int ranks = GetParam();
  for (const char* balancer : {"time-based", "lod-aware", "cache-aware"}) {
    for (const parallel::Mode mode : {parallel::Mode::SortFirst, parallel::Mode::SortLast}) {
      parallel::FrameOptions c = configFor(mode);
      c.balancer = loadbalance::parseBalancer(balancer).value();
      c.fill = loadbalance::FillMeasure::fragments;
      const Flown flown = fly(*f, ranks, c);
      expectOneRanksFrames(*f, flown, std::string(balancer) + ", " + std::string(parallel::modeName(mode)));
      for (const auto& all : flown.stats) {
        EXPECT_EQ(all.front().balance.balancer, balancer);
        EXPECT_GE(all.front().frame.fragments, 0) << "fill = fragments measures the fill";
      }
    }
  }
}

TEST_P(RankFrameAtRanks, RadixKCompositesWithTheFactorsRankZeroSendsInTheHeader) {
  REQUIRE_FIXTURE(f);
  const int ranks = GetParam();
  parallel::FrameOptions c = configFor(parallel::Mode::SortLast);
  c.compositor = parallel::CompositorId::radixK;
  const Flown flown = fly(*f, ranks, c);
  expectOneRanksFrames(*f, flown, "radix-k on " + std::to_string(ranks));
  // A fixed radix-k's header carries the factors every rank's would choose.
  const std::string expected = ranks > 1 ? "radix-k " + parallel::describeRadices(parallel::radixKFactors(
                                                            ranks, 0, parallel::compositorOptions(c, ranks)))
                                         : "radix-k";
  for (const auto& frame : flown.stats) {
    for (const parallel::RankStats& r : frame) {
      EXPECT_EQ(r.composite.compositor, expected);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(OddAndEvenRankCounts, RankFrameAtRanks, ::testing::Values(1, 2, 3, 5));

// Hybrid on (ranks, groups): strips over the groups, ranges within each.
class Hybrid : public ::testing::TestWithParam<std::pair<int, int>> {
protected:
  static parallel::FrameOptions config(int groups) {
    parallel::FrameOptions c = configFor(parallel::Mode::Hybrid);
    c.groups = groups;
    return c;
  }
};

TEST_P(Hybrid, CompositesIntoTheOneRankFrameWithEveryCompositorAndBalancer) {
  REQUIRE_FIXTURE(f);
  const auto [ranks, groups] = GetParam();
  const std::string on = " on " + std::to_string(ranks) + " ranks in " + std::to_string(groups) + " groups";
  for (const char* compositor : {"serial", "direct-send", "binary-swap", "radix-k", "auto"}) {
    parallel::FrameOptions c = config(groups);
    if (std::string_view(compositor) != "auto") {
      c.compositor = parallel::parseCompositor(compositor).value();
    }
    expectOneRanksFrames(*f, fly(*f, ranks, c), std::string(compositor) + on);
  }
  for (const char* balancer : {"time-based", "lod-aware", "cache-aware"}) {
    parallel::FrameOptions c = config(groups);
    c.balancer = loadbalance::parseBalancer(balancer).value();
    c.roi = true;
    c.codec = parallel::codecByName("lz4").value();
    expectOneRanksFrames(*f, fly(*f, ranks, c), std::string(balancer) + ", ROI and lz4" + on);
  }
}

TEST_P(Hybrid, SplitsStripsOverTheGroupsAndRangesWithinEach) {
  REQUIRE_FIXTURE(f);
  const auto [ranks, groups] = GetParam();
  const Flown flown = fly(*f, ranks, config(groups));
  ASSERT_EQ(flown.stats.size(), std::size_t(kFrames));
  const int size = ranks / groups;
  for (const auto& all : flown.stats) {
    ASSERT_EQ(all.size(), std::size_t(ranks));
    // The bounds: G + 1 strip columns from 0 to the width, then G runs of size + 1 ranges from 0 to 1.
    const std::vector<double>& b = all.front().balance.bounds;
    ASSERT_EQ(b.size(), std::size_t(groups + 1 + groups * (size + 1)));
    EXPECT_EQ(b.front(), 0.0);
    EXPECT_EQ(b[std::size_t(groups)], double(kWidth));
    for (int g = 0; g < groups; ++g) {
      const std::size_t first = std::size_t(groups) + 1 + std::size_t(g) * std::size_t(size + 1);
      EXPECT_EQ(b[first], 0.0);
      EXPECT_EQ(b[first + std::size_t(size)], 1.0);
    }
    // Each rank reads back its group's strip: the windows add up to size frames.
    std::int64_t read = 0;
    for (const parallel::RankStats& s : all) {
      read += s.composite.roiPixels;
    }
    EXPECT_EQ(read, std::int64_t(size) * kWidth * kHeight);
    EXPECT_GT(all.front().composite.virtualFrameMs, 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(RanksAndGroups, Hybrid,
                         ::testing::Values(std::pair{1, 1}, std::pair{2, 1}, std::pair{2, 2}, std::pair{3, 1},
                                           std::pair{3, 3}, std::pair{4, 2}, std::pair{6, 2}, std::pair{6, 3}),
                         [](const auto& param) {
                           return std::to_string(param.param.first) + "ranks_" + std::to_string(param.param.second) +
                                  "groups";
                         });

// mode = "auto": frame 0 runs sort-first, then rank 0 checks the scaling
// model on the measured ranks and runs its choice; every frame is the one
// rank's, and the check's frame names the choice and every candidate.
TEST_P(RankFrameAtRanks, AutoPicksAConfigurationFromTheModelAndKeepsTheFrame) {
  REQUIRE_FIXTURE(f);
  const int ranks = GetParam();
  const Flown flown = fly(*f, ranks, configFor(parallel::Mode::Auto));
  expectOneRanksFrames(*f, flown, "auto on " + std::to_string(ranks));
  ASSERT_EQ(flown.stats.size(), std::size_t(kFrames));
  EXPECT_TRUE(flown.stats[0].front().balance.autoChoice.empty()) << "frame 0 has nothing measured to choose from";
  const loadbalance::BalanceStats& checked = flown.stats[1].front().balance;
  ASSERT_FALSE(checked.autoChoice.empty());
  // sort-first, and sort-last and hybrid for every divisor with each of the four compositors.
  int divisors = 0;
  for (int g = 1; g < ranks; ++g) {
    divisors += ranks % g == 0 ? 1 : 0;
  }
  EXPECT_EQ(checked.autoPredictedMs.size(), std::size_t(1 + 4 * divisors));
  bool found = false;
  double least = 1e300;
  for (const auto& [candidate, ms] : checked.autoPredictedMs) {
    EXPECT_GT(ms, 0.0) << candidate;
    least = std::min(least, ms);
    if (candidate == checked.autoChoice) {
      found = true;
      EXPECT_DOUBLE_EQ(ms, least) << "the first check takes the fastest: " << candidate;
    }
  }
  EXPECT_TRUE(found) << checked.autoChoice;
  EXPECT_TRUE(flown.stats[2].front().balance.autoChoice.empty()) << "the next check is 16 frames on";
  const std::string line = parallel::statsLine(flown.stats[1].front());
  EXPECT_NE(line.find("\"auto_predicted_ms\""), std::string::npos) << line;
}

// mode = "auto" with codec = "auto": the candidates are priced with each
// codec the chooser has probed (after frame 0, all of them), each with its
// fastest, and named with it; the frames stay the one rank's.
TEST_P(RankFrameAtRanks, AutoPricesItsCandidatesWithTheProbedCodecs) {
  REQUIRE_FIXTURE(f);
  const int ranks = GetParam();
  if (ranks < 2) {
    GTEST_SKIP() << "one rank sends nothing";
  }
  parallel::FrameOptions c = configFor(parallel::Mode::Auto);
  c.codec.reset();
  const Flown flown = fly(*f, ranks, c);
  expectOneRanksFrames(*f, flown, "auto, codec auto, on " + std::to_string(ranks));
  const loadbalance::BalanceStats& checked = flown.stats[1].front().balance;
  ASSERT_FALSE(checked.autoPredictedMs.empty());
  int coded = 0;
  double least = 1e300;
  for (const auto& [candidate, ms] : checked.autoPredictedMs) {
    least = std::min(least, ms);
    for (const char* codec : {" rle64", " lz4", " zstd", " rle-component", " rle-swizzle"}) {
      const std::string_view name(codec);
      coded += candidate.size() > name.size() && candidate.ends_with(name) ? 1 : 0;
    }
  }
  // At 1 Gbit, a 320x256 window of colour and depth (655 KB, 5.7 ms raw)
  // codes to a fraction in well under a millisecond: some candidate codes.
  EXPECT_GT(coded, 0) << checked.autoChoice;
  bool found = false;
  for (const auto& [candidate, ms] : checked.autoPredictedMs) {
    if (candidate == checked.autoChoice) {
      found = true;
      EXPECT_DOUBLE_EQ(ms, least) << candidate;
    }
  }
  EXPECT_TRUE(found) << checked.autoChoice;
}

TEST(Hybrid, RefusesGroupsThatDoNotDivideTheRanks) {
  REQUIRE_FIXTURE(f);
  for (const auto& [ranks, groups] : {std::pair{3, 2}, std::pair{4, 3}, std::pair{2, 3}, std::pair{2, 0}}) {
    parallel::FrameOptions c = configFor(parallel::Mode::Hybrid);
    c.groups = groups;
    const Flown flown = fly(*f, ranks, c);
    EXPECT_TRUE(flown.aborted) << ranks << " ranks, " << groups << " groups";
    EXPECT_NE(flown.errors.front().find("divides the rank count"), std::string::npos) << flown.errors.front();
  }
}

TEST(RankFrame, CompleteFramesSettleEveryRanksShareBeforeTheTimedFrame) {
  REQUIRE_FIXTURE(f);
  parallel::FrameOptions c = configFor(parallel::Mode::SortLast);
  c.complete = true;
  std::atomic<int> settles{0};
  const Flown flown = fly(*f, 3, c, [&](int, CpuRankRenderer& r) { r.onSettle = [&] { ++settles; }; });
  expectOneRanksFrames(*f, flown, "complete");
  EXPECT_EQ(settles.load(), 3 * kFrames);
  // Without it, and without waiting for tiles, no frame waits.
  settles = 0;
  expectOneRanksFrames(*f,
                       fly(*f, 3, configFor(parallel::Mode::SortLast),
                           [&](int, CpuRankRenderer& r) { r.onSettle = [&] { ++settles; }; }),
                       "not complete");
  EXPECT_EQ(settles.load(), 0);
}

TEST(RankFrame, ARanksFailedStoreEndsTheRunWithItsMessage) {
  REQUIRE_FIXTURE(f);
  const Flown flown = fly(*f, 3, configFor(parallel::Mode::SortFirst), [](int rank, CpuRankRenderer& r) {
    if (rank == 1) {
      r.fatal = "store.pack: read failed at tile (2, 1, 1)";
    }
  });
  EXPECT_TRUE(flown.aborted);
  EXPECT_EQ(flown.errors[1], "store.pack: read failed at tile (2, 1, 1)");
  EXPECT_TRUE(flown.frames.empty());
}

TEST(RankFrame, ARankThatSelectsAnotherSetEndsTheRunNamingIt) {
  REQUIRE_FIXTURE(f);
  for (const parallel::Mode mode : {parallel::Mode::SortFirst, parallel::Mode::SortLast}) {
    // Rank 2 runs with another threshold (a stale configuration on its node).
    const Flown flown = fly(*f, 3, configFor(mode), [](int rank, CpuRankRenderer& r) {
      if (rank == 2) {
        r.selection.pixelThreshold = 4;
      }
    });
    EXPECT_TRUE(flown.aborted);
    EXPECT_NE(flown.errors[0].find("the ranks disagree: rank 2 selected another rendering set"), std::string::npos)
        << flown.errors[0];
    EXPECT_TRUE(flown.frames.empty()) << "no frame of a run whose ranks disagree";
  }
}

TEST(RankFrame, TransmitOnlyDrawsNothingAndStillComposites) {
  REQUIRE_FIXTURE(f);
  parallel::FrameOptions c = configFor(parallel::Mode::SortLast);
  c.benchmark = parallel::Benchmark::transmitOnly;
  std::atomic<int> selects{0};
  const Flown flown = fly(*f, 2, c, [&](int, CpuRankRenderer& r) { r.onSelect = [&] { ++selects; }; });
  for (const std::string& e : flown.errors) {
    ASSERT_TRUE(e.empty()) << e;
  }
  ASSERT_EQ(flown.stats.size(), std::size_t(kFrames));
  for (const auto& all : flown.stats) {
    for (const parallel::RankStats& s : all) {
      EXPECT_EQ(s.frame.triangles, 0);
      EXPECT_GT(s.composite.bytesSent + s.composite.bytesReceived, 0u);
    }
  }
  // Only rank 0's coordinator selects (for the split); no rank selects to draw.
  EXPECT_EQ(selects.load(), kFrames);
}

} // namespace
