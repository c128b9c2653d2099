#include "PartialImages.h"

#include <parallel/Compositor.h>
#include <parallel/InProcessCluster.h>
#include <parallel/LinkModel.h>

#include <gtest/gtest.h>

#include <atomic>
#include <functional>
#include <mutex>
#include <string>
#include <tuple>

using parallel::Communicator;
using parallel::InProcessCluster;
using parallel::PartialImage;
using parallel::Trace;
using parterra::test::partialImage;
using parterra::test::Scene;

namespace {

constexpr std::array<std::uint8_t, 4> sky{40, 90, 200, 255};

struct Frame {
  terrain::Image image;      // root's result
  std::string error;         // the first error any rank returned
  std::vector<Trace> traces; // per rank
  int nonEmptyElsewhere = 0; // non-root ranks that returned pixels
};

using MakeCompositor = std::function<std::unique_ptr<parallel::Compositor>()>;

// Composites one frame on n in-process ranks, rank r passing images[r] to the compositor `make` gives.
Frame compositeOnCluster(const MakeCompositor& make, const std::vector<PartialImage>& images, int root) {
  const int n = int(images.size());
  Frame frame;
  frame.traces.resize(std::size_t(n));
  std::mutex mutex;
  InProcessCluster::run(
      n,
      [&](Communicator& comm) {
        auto compositor = make();
        Trace trace;
        trace.rank = comm.rank();
        auto result = compositor->composite(comm, images[std::size_t(comm.rank())], sky, root, trace);
        const std::lock_guard lock(mutex);
        frame.traces[std::size_t(comm.rank())] = std::move(trace);
        if (!result) {
          frame.error = frame.error.empty() ? result.error() : frame.error;
        } else if (comm.rank() == root) {
          frame.image = std::move(result).value();
        } else if (result->width != 0 || !result->rgba.empty()) {
          ++frame.nonEmptyElsewhere;
        }
      },
      std::chrono::seconds(20));
  return frame;
}

// The same with the compositor called `name`.
Frame compositeOnCluster(const std::string& name, const std::vector<PartialImage>& images, int root,
                         const parallel::CompositorOptions& options = {}) {
  return compositeOnCluster([&] { return parallel::makeCompositor(name, options).value(); }, images, root);
}

std::vector<PartialImage> scene(Scene s, std::uint64_t seed, int n, int w, int h) {
  std::vector<PartialImage> images;
  images.reserve(std::size_t(n));
  for (int r = 0; r < n; ++r) {
    images.push_back(partialImage(s, seed, r, n, w, h));
  }
  return images;
}

void expectMatchesReference(const std::string& name, const std::vector<PartialImage>& images, int root,
                            const std::string& what) {
  const Frame frame = compositeOnCluster(name, images, root);
  ASSERT_TRUE(frame.error.empty()) << what << ": " << frame.error;
  EXPECT_EQ(frame.nonEmptyElsewhere, 0) << what;
  const terrain::Image expected = parterra::test::referenceComposite(images, sky);
  const std::string difference = parterra::test::imageDifference(frame.image, expected);
  EXPECT_TRUE(difference.empty()) << name << ", " << what << ", root " << root << ": " << difference;
}

std::vector<int> roots(int n) {
  std::vector<int> r{0};
  if (n > 2) {
    r.push_back(n / 2);
  }
  if (n > 1) {
    r.push_back(n - 1);
  }
  return r;
}

class EveryCompositor : public ::testing::TestWithParam<std::tuple<std::string, int>> {
protected:
  std::string name() const { return std::get<0>(GetParam()); }
  int ranks() const { return std::get<1>(GetParam()); }
  void expectScene(Scene s, int w, int h, int seeds = 1) {
    for (int seed = 1; seed <= seeds; ++seed) {
      for (const int root : roots(ranks())) {
        expectMatchesReference(name(), scene(s, std::uint64_t(seed), ranks(), w, h), root,
                               std::string(parterra::test::sceneName(s)) + " " + std::to_string(w) + "x" +
                                   std::to_string(h) + " seed " + std::to_string(seed));
      }
    }
  }
};

} // namespace

TEST_P(EveryCompositor, MatchesBruteForceOnRandomRegionsWithHolesAndTies) {
  expectScene(Scene::random, 37, 23, 4);
  expectScene(Scene::random, 64, 48, 2);
}

TEST_P(EveryCompositor, GivesTheBackgroundWhereEveryRankIsSkyOrEmpty) { expectScene(Scene::background, 19, 11); }

TEST_P(EveryCompositor, KeepsASinglePixel) { expectScene(Scene::onePixel, 23, 17, 3); }

TEST_P(EveryCompositor, GivesEqualDepthsToTheLowestRank) {
  expectScene(Scene::equalDepth, 16, 9);
  const Frame frame = compositeOnCluster(name(), scene(Scene::equalDepth, 1, ranks(), 16, 9), 0);
  const PartialImage rank0 = partialImage(Scene::equalDepth, 1, 0, ranks(), 16, 9);
  EXPECT_EQ(frame.image.rgba, rank0.regions[0].rgba);
}

TEST_P(EveryCompositor, HandlesRegionsTouchingTheEdges) { expectScene(Scene::edges, 13, 10, 2); }

TEST_P(EveryCompositor, HandlesAOneByOneViewport) {
  expectScene(Scene::random, 1, 1, 3);
  expectScene(Scene::onePixel, 1, 1);
}

TEST_P(EveryCompositor, HandlesOddSizesAndMoreRanksThanRows) {
  expectScene(Scene::random, 7, 5, 3);
  expectScene(Scene::random, 3, 2, 2);
  expectScene(Scene::random, 1, 9, 2);
  expectScene(Scene::edges, 7, 5);
}

TEST_P(EveryCompositor, GivesOverlappingColourOnlyRegionsToTheLowestRank) {
  // Colour-only and overlapping: no shortcut for disjoint strips applies.
  const int w = 11, h = 5;
  std::vector<PartialImage> images;
  for (int k = 0; k < ranks(); ++k) {
    PartialImage image{w, h, {}};
    parallel::PixelRegion r;
    r.rect = {std::min(k, w - 1), 0, w, h};
    r.rgba.assign(std::size_t(r.rect.area()) * 4, std::uint8_t(40 * k + 1));
    image.regions.push_back(std::move(r));
    images.push_back(std::move(image));
  }
  const Frame frame = compositeOnCluster(name(), images, 0);
  ASSERT_TRUE(frame.error.empty()) << frame.error;
  terrain::Image expected = parterra::test::referenceComposite(images, sky);
  expected.depth.clear();
  EXPECT_EQ(parterra::test::imageDifference(frame.image, expected), "");
  EXPECT_EQ(frame.image.rgba[std::size_t(w - 1) * 4], 1) << "rank 0 covers every column and wins";
}

TEST_P(EveryCompositor, AssemblesSortFirstColourStripsExactly) {
  const int w = 29;
  const int h = 7;
  const auto images = scene(Scene::sortFirst, 5, ranks(), w, h);
  const Frame frame = compositeOnCluster(name(), images, 0);
  ASSERT_TRUE(frame.error.empty()) << frame.error;
  EXPECT_TRUE(frame.image.depth.empty()) << "colour-only inputs give a colour-only image";
  terrain::Image expected;
  expected.width = w;
  expected.height = h;
  expected.rgba.resize(expected.pixels() * 4);
  for (const auto& image : images) {
    const auto& strip = image.regions[0];
    const int sw = strip.rect.x1 - strip.rect.x0;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < sw; ++x) {
        for (int c = 0; c < 4; ++c) {
          expected.rgba[(std::size_t(y) * w + std::size_t(strip.rect.x0 + x)) * 4 + std::size_t(c)] =
              strip.rgba[(std::size_t(y) * std::size_t(sw) + std::size_t(x)) * 4 + std::size_t(c)];
        }
      }
    }
  }
  EXPECT_EQ(frame.image.rgba, expected.rgba);
}

TEST_P(EveryCompositor, RecordsMatchedTransfersAndItsStages) {
  const auto images = scene(Scene::random, 3, ranks(), 40, 30);
  const Frame frame = compositeOnCluster(name(), images, 0);
  ASSERT_TRUE(frame.error.empty()) << frame.error;
  std::int64_t sent = 0;
  std::int64_t received = 0;
  for (const Trace& t : frame.traces) {
    sent += t.bytesSent();
    received += t.bytesReceived();
    for (const auto& e : t.events) {
      EXPECT_GE(e.ms, 0.0);
      if (e.kind == parallel::EventKind::send || e.kind == parallel::EventKind::receive) {
        EXPECT_GE(e.tag, parallel::tags::compositingBegin);
        EXPECT_LT(e.tag, parallel::tags::traceBegin);
        EXPECT_NE(e.peer, t.rank);
      }
    }
  }
  EXPECT_EQ(sent, received);
  EXPECT_GT(frame.traces[0].stageMs("composite") + frame.traces[0].stageMs("assemble"), 0.0);
  if (ranks() > 1) {
    EXPECT_GT(sent, 0);
    for (const char* stage : {"compress", "transmit", "wait", "decompress", "composite", "assemble"}) {
      const bool seen = std::any_of(frame.traces.begin(), frame.traces.end(), [&](const Trace& t) {
        return std::any_of(t.events.begin(), t.events.end(), [&](const auto& e) { return e.stage == stage; });
      });
      EXPECT_TRUE(seen) << stage;
    }
  }
  const auto replayed = parallel::replay(frame.traces);
  ASSERT_TRUE(replayed.ok()) << replayed.error();
  EXPECT_GT(replayed->frameMs, 0.0);
}

TEST_P(EveryCompositor, PlansTheEventsItRecords) {
  for (const int root : roots(ranks())) {
    for (const bool rootDepth : {true, false}) {
      parallel::CompositorOptions options;
      options.rootDepth = rootDepth;
      parallel::ScheduleModel model;
      model.width = 21;
      model.height = 6;
      const auto images = scene(Scene::fullCoverage, 2, ranks(), model.width, model.height);
      const Frame frame = compositeOnCluster(name(), images, root, options);
      ASSERT_TRUE(frame.error.empty()) << frame.error;
      const auto compositor = parallel::makeCompositor(name(), options);
      const auto planned = (*compositor)->plan(ranks(), root, model);
      ASSERT_EQ(planned.size(), frame.traces.size());
      for (std::size_t r = 0; r < planned.size(); ++r) {
        const auto& real = frame.traces[r].events;
        const auto& plan = planned[r].events;
        ASSERT_EQ(plan.size(), real.size()) << "rank " << r << ", root " << root;
        for (std::size_t i = 0; i < plan.size(); ++i) {
          EXPECT_EQ(plan[i].kind, real[i].kind) << "rank " << r << " event " << i;
          EXPECT_EQ(plan[i].stage, real[i].stage) << "rank " << r << " event " << i;
          EXPECT_EQ(plan[i].peer, real[i].peer) << "rank " << r << " event " << i;
          EXPECT_EQ(plan[i].tag, real[i].tag) << "rank " << r << " event " << i;
          EXPECT_EQ(plan[i].bytes, real[i].bytes) << "rank " << r << " event " << i << " root " << root;
        }
      }
      EXPECT_TRUE(parallel::replay(planned).ok());
    }
  }
}

TEST_P(EveryCompositor, LeavesDepthOutOfRootsImageWhenAskedTo) {
  parallel::CompositorOptions options;
  options.rootDepth = false;
  const auto images = scene(Scene::random, 6, ranks(), 30, 17);
  const Frame frame = compositeOnCluster(name(), images, ranks() - 1, options);
  ASSERT_TRUE(frame.error.empty()) << frame.error;
  terrain::Image expected = parterra::test::referenceComposite(images, sky);
  expected.depth.clear();
  EXPECT_EQ(parterra::test::imageDifference(frame.image, expected), "");
}

TEST_P(EveryCompositor, ReportsABadRankOnRootWithoutHanging) {
  const int n = ranks();
  for (const int bad : {0, n - 1}) {
    auto images = scene(Scene::random, 4, n, 20, 10);
    images[std::size_t(bad)].regions.push_back({{15, 5, 25, 6}, std::vector<std::uint8_t>(40), {}}); // past the edge
    const Frame frame = compositeOnCluster(name(), images, 0);
    EXPECT_NE(frame.error.find("rank " + std::to_string(bad)), std::string::npos) << frame.error;
    EXPECT_NE(frame.error.find("not inside"), std::string::npos) << frame.error;
  }
  if (n > 1) {
    auto images = scene(Scene::random, 4, n, 20, 10);
    images[std::size_t(n - 1)].width = 21; // a different viewport
    images[std::size_t(n - 1)].regions.clear();
    const Frame frame = compositeOnCluster(name(), images, 0);
    EXPECT_NE(frame.error.find("21x10"), std::string::npos) << frame.error;
  }
  auto images = scene(Scene::random, 4, n, 20, 10);
  images[0].width = -3; // nonsense on root
  const Frame frame = compositeOnCluster(name(), images, 0);
  EXPECT_NE(frame.error.find("rank 0"), std::string::npos) << frame.error;
}

TEST_P(EveryCompositor, RefusesARootOutsideTheRanksOnEveryRank) {
  const auto images = scene(Scene::random, 1, ranks(), 8, 8);
  std::atomic<int> refused{0};
  InProcessCluster::run(ranks(), [&](Communicator& comm) {
    auto compositor = parallel::makeCompositor(name());
    Trace trace;
    const auto result = (*compositor)->composite(comm, images[std::size_t(comm.rank())], sky, ranks(), trace);
    refused += result.ok() ? 0 : 1;
    EXPECT_TRUE(trace.events.empty());
  });
  EXPECT_EQ(refused, ranks());
}

INSTANTIATE_TEST_SUITE_P(OddProcessCounts, EveryCompositor,
                         ::testing::Combine(::testing::Values("serial", "direct-send", "binary-swap", "radix-k",
                                                              "auto"),
                                            ::testing::Range(1, 8)),
                         [](const auto& param) {
                           std::string name = std::get<0>(param.param);
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name + "_" + std::to_string(std::get<1>(param.param)) + "ranks";
                         });

class AllCompositors : public ::testing::TestWithParam<int> {};

TEST_P(AllCompositors, ProduceBitIdenticalImages) {
  const int n = GetParam();
  for (const Scene s : {Scene::random, Scene::edges, Scene::equalDepth}) {
    const auto images = scene(s, 11, n, 33, 14);
    const Frame serial = compositeOnCluster("serial", images, n - 1);
    ASSERT_TRUE(serial.error.empty()) << serial.error;
    for (const char* name : {"direct-send", "binary-swap", "radix-k", "auto"}) {
      const Frame other = compositeOnCluster(name, images, n - 1);
      ASSERT_TRUE(other.error.empty()) << other.error;
      EXPECT_EQ(parterra::test::imageDifference(other.image, serial.image), "") << name;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(OddProcessCounts, AllCompositors, ::testing::Range(1, 8));

class RadixK : public ::testing::TestWithParam<int> {};

TEST_P(RadixK, GivesTheReferenceImageOnEveryFactorisation) {
  const int n = GetParam();
  const auto factorisations = parallel::radixKFactorisations(n);
  ASSERT_FALSE(n > 1 && factorisations.empty());
  for (const auto& radices : factorisations) {
    int product = 1;
    for (const int k : radices) {
      EXPECT_GE(k, 2);
      product *= k;
    }
    EXPECT_EQ(product, n) << parallel::describeRadices(radices);
    for (const Scene s : {Scene::random, Scene::edges, Scene::equalDepth, Scene::onePixel}) {
      for (const int root : roots(n)) {
        // 37x5: fewer rows than some bands have ranks, so some bands are empty.
        for (const auto& [w, h] : {std::pair{33, 14}, std::pair{37, 5}}) {
          const auto images = scene(s, 7, n, w, h);
          const Frame frame =
              compositeOnCluster([&] { return parallel::makeRadixKCompositor({}, radices); }, images, root);
          ASSERT_TRUE(frame.error.empty()) << frame.error;
          EXPECT_EQ(parterra::test::imageDifference(frame.image, parterra::test::referenceComposite(images, sky)), "")
              << parallel::describeRadices(radices) << " " << parterra::test::sceneName(s) << " root " << root;
          // The plan has the events composite() recorded, rank by rank.
          const auto planned = parallel::makeRadixKCompositor({}, radices)->plan(n, root, {w, h});
          ASSERT_EQ(planned.size(), frame.traces.size());
          for (std::size_t r = 0; r < planned.size(); ++r) {
            ASSERT_EQ(planned[r].events.size(), frame.traces[r].events.size()) << "rank " << r;
            for (std::size_t e = 0; e < planned[r].events.size(); ++e) {
              EXPECT_EQ(planned[r].events[e].kind, frame.traces[r].events[e].kind) << "rank " << r << " event " << e;
              EXPECT_EQ(planned[r].events[e].peer, frame.traces[r].events[e].peer) << "rank " << r << " event " << e;
              EXPECT_EQ(planned[r].events[e].tag, frame.traces[r].events[e].tag) << "rank " << r << " event " << e;
            }
          }
        }
      }
    }
  }
}

TEST_P(RadixK, RefusesFactorsThatDoNotMultiplyToTheRankCountOnEveryRank) {
  const int n = GetParam();
  const auto images = scene(Scene::random, 1, n, 8, 8);
  for (const std::vector<int>& radices : {std::vector<int>{n + 1}, std::vector<int>{2, n}, std::vector<int>{1, n}}) {
    std::atomic<int> refused{0};
    InProcessCluster::run(n, [&](Communicator& comm) {
      auto compositor = parallel::makeRadixKCompositor({}, radices);
      Trace trace;
      const auto result = compositor->composite(comm, images[std::size_t(comm.rank())], sky, 0, trace);
      if (!result.ok()) {
        ++refused;
        EXPECT_NE(result.error().find(std::to_string(n) + " ranks"), std::string::npos) << result.error();
      }
      EXPECT_TRUE(trace.events.empty());
    });
    EXPECT_EQ(refused, n) << parallel::describeRadices(radices);
  }
}

INSTANTIATE_TEST_SUITE_P(OneToEightRanks, RadixK, ::testing::Range(1, 9));

TEST(RadixK, ListsEveryOrderedFactorisationOfSmallRankCounts) {
  using V = std::vector<std::vector<int>>;
  EXPECT_EQ(parallel::radixKFactorisations(1), V{{}});
  EXPECT_EQ(parallel::radixKFactorisations(7), V{{7}});
  EXPECT_EQ(parallel::radixKFactorisations(6), (V{{2, 3}, {3, 2}, {6}}));
  EXPECT_EQ(parallel::radixKFactorisations(8), (V{{2, 2, 2}, {2, 4}, {4, 2}, {8}}));
  EXPECT_EQ(parallel::describeRadices({4, 2}), "4x2");
}

// Its candidates include one round of N (direct send) and, at powers of two,
// rounds of 2 (binary swap's pattern), so the model's choice is never slower
// than either; from 64 ranks on, per-message latency makes fewer messages than
// direct send's N - 1 per rank pay (on the default 1 Gbit link model).
TEST(RadixK, IsNeverSlowerThanBinarySwapOrDirectSendInTheModelAndBeatsBothFromSixtyFourRanks) {
  const parallel::CompositorOptions options;
  for (const int n : {2, 3, 4, 6, 8, 16, 32, 64}) { // 128 and 256: doc/compositing-core.md
    const auto radix = parallel::replay(parallel::makeRadixKCompositor(options)->plan(n, 0, options.model));
    const auto swap = parallel::replay(parallel::makeBinarySwapCompositor(options)->plan(n, 0, options.model));
    const auto direct = parallel::replay(parallel::makeDirectSendCompositor(options)->plan(n, 0, options.model));
    ASSERT_TRUE(radix.ok() && swap.ok() && direct.ok());
    const std::string what =
        std::to_string(n) + " ranks, " + parallel::describeRadices(parallel::radixKFactors(n, 0, options));
    EXPECT_LE(radix->frameMs, swap->frameMs) << what;
    EXPECT_LE(radix->frameMs, direct->frameMs) << what;
    if (n >= 64) {
      EXPECT_LT(radix->frameMs, std::min(swap->frameMs, direct->frameMs)) << what;
    }
  }
}
TEST(MakeCompositor, RefusesAnUnknownNameListingTheValidOnes) {
  const auto made = parallel::makeCompositor("tree");
  ASSERT_FALSE(made.ok());
  EXPECT_NE(made.error().find("tree"), std::string::npos);
  EXPECT_NE(made.error().find("serial, direct-send, binary-swap, radix-k, auto"), std::string::npos) << made.error();
  for (const auto name : parallel::compositorNames()) {
    const auto c = parallel::makeCompositor(name);
    ASSERT_TRUE(c.ok()) << name;
    EXPECT_EQ((*c)->name(), name);
  }
}

TEST(AutoCompositor, PicksSerialForOneRankAndSortFirstStrips) {
  parallel::CompositorOptions options;
  EXPECT_EQ(parallel::autoChoice(1, 0, options), "serial");
  options.model.depth = false;
  options.model.coverage = 1.0 / 4;
  EXPECT_EQ(parallel::autoChoice(4, 0, options), "serial");
}

TEST(AutoCompositor, PicksAParallelAlgorithmForFullScreenDepthOnManyRanks) {
  const parallel::CompositorOptions options;
  for (int n = 3; n <= 8; ++n) {
    EXPECT_NE(parallel::autoChoice(n, 0, options), "serial") << n << " ranks";
  }
}

TEST(AutoCompositor, ModelsDirectSendFasterThanSerialAtSixRanks) {
  // Serial funnels 5 full frames into root's link; direct send spreads them.
  const parallel::ScheduleModel model;
  const auto serial = parallel::replay(parallel::makeSerialCompositor()->plan(6, 0, model));
  const auto direct = parallel::replay(parallel::makeDirectSendCompositor()->plan(6, 0, model));
  ASSERT_TRUE(serial.ok() && direct.ok());
  const double frame = 1280.0 * 1024 * 8 / 115e6 * 1e3; // one full colour+depth frame on 1 Gbit, ms
  EXPECT_GT(serial->frameMs, 5 * frame);
  EXPECT_LT(direct->frameMs, 2 * frame);
}
