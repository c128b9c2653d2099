// The scaling model on synthetic traces whose costs are known: the fit
// recovers the rates, the splits follow the modes, hybrid's extremes are the
// pure modes, and what cannot run is refused.

#include <parallel/ScalingModel.h>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

// A frame of 12 x 10 tiles over a 640x512 viewport, `seed` varying their triangles and footprints.
parallel::TraceFrame syntheticFrame(int frame, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> triangles(500, 5000), fill(0.2, 1.0);
  parallel::TraceFrame f;
  f.frame = frame;
  f.width = 640;
  f.height = 512;
  for (int y = 0; y < 10; ++y) {
    for (int x = 0; x < 12; ++x) {
      loadbalance::Tile t;
      t.key = std::uint64_t(y) * 12 + std::uint64_t(x);
      t.begin = x * 640 / 12;
      t.end = (x + 1) * 640 / 12 + (x < 11 ? 8 : 0); // neighbours overlap a little, as screen rectangles do
      t.triangles = triangles(rng);
      t.pixels = fill(rng) * (t.end - t.begin) * 51.2;
      t.bytes = 4096;
      f.tiles.push_back(t);
    }
  }
  return f;
}

constexpr double kPerTriangle = 2e-5, kPerPixel = 3e-6, kPerWindowPixel = 1e-7, kSelect = 0.3;

std::vector<parallel::TraceFrame> syntheticTrace(int frames) {
  std::vector<parallel::TraceFrame> out;
  for (int i = 0; i < frames; ++i) {
    parallel::TraceFrame f = syntheticFrame(i, 17u + unsigned(i));
    f.selectMs = kSelect;
    f.clearMs = kPerWindowPixel * f.width * f.height;
    f.renderMs = f.clearMs + kPerTriangle * f.triangles() + kPerPixel * f.pixels();
    out.push_back(std::move(f));
  }
  return out;
}

parallel::Scenario scenario(parallel::Mode mode, int ranks, int groups = 1,
                            parallel::CompositorId compositor = parallel::CompositorId::directSend) {
  parallel::Scenario s;
  s.mode = mode;
  s.ranks = ranks;
  s.groups = groups;
  s.compositor = compositor;
  return s;
}

double frameMs(const parallel::TraceFrame& f, const parallel::RenderRates& r, const parallel::Scenario& s) {
  auto p = parallel::predict(f, r, s);
  EXPECT_TRUE(p.ok()) << parallel::describe(s) << ": " << (p.ok() ? "" : p.error());
  return p.ok() ? p->frameMs : 0.0;
}

} // namespace

TEST(ScalingModel, TheFitRecoversTheRatesOfATraceWithKnownCosts) {
  const parallel::RenderRates r = parallel::fitRates(syntheticTrace(8));
  EXPECT_NEAR(r.msPerTriangle, kPerTriangle, kPerTriangle * 1e-6);
  EXPECT_NEAR(r.msPerPixel, kPerPixel, kPerPixel * 1e-6);
  EXPECT_NEAR(r.msPerWindowPixel, kPerWindowPixel, kPerWindowPixel * 1e-9);
  EXPECT_DOUBLE_EQ(r.selectMs, kSelect);
  // One frame cannot tell triangles from fill: triangles alone, exact on that frame.
  const auto one = syntheticTrace(1);
  const parallel::RenderRates alone = parallel::fitRates(one);
  EXPECT_EQ(alone.msPerPixel, 0.0);
  EXPECT_NEAR(alone.ms(0, one[0].triangles(), one[0].pixels()), one[0].renderMs - one[0].clearMs, 1e-9);
}

TEST(ScalingModel, OneRankIsTheTracesOwnFrame) {
  const auto trace = syntheticTrace(4);
  const parallel::RenderRates r = parallel::fitRates(trace);
  for (const parallel::TraceFrame& f : trace) {
    auto p = parallel::predict(f, r, scenario(parallel::Mode::SortLast, 1));
    ASSERT_TRUE(p.ok()) << p.error();
    EXPECT_NEAR(p->drawMs, f.selectMs + f.renderMs, 1e-6);
    EXPECT_GE(p->frameMs, p->drawMs);
    EXPECT_EQ(p->bytesSent, 0.0);
  }
}

TEST(ScalingModel, DrawingScalesWithTheRanksAndSerialCompositingFunnelsIntoOnePort) {
  const auto trace = syntheticTrace(4);
  const parallel::RenderRates r = parallel::fitRates(trace);
  const parallel::TraceFrame& f = trace[1];
  double lastDraw = 1e9;
  for (const int n : {1, 2, 4, 8}) {
    auto p = parallel::predict(f, r, scenario(parallel::Mode::SortLast, n));
    ASSERT_TRUE(p.ok()) << p.error();
    EXPECT_LT(p->drawMs, lastDraw) << n << " ranks";
    lastDraw = p->drawMs;
  }
  // Serial: 7 full colour + depth frames into rank 0's one link.
  auto serial = parallel::predict(f, r, scenario(parallel::Mode::SortLast, 8, 1, parallel::CompositorId::serial));
  ASSERT_TRUE(serial.ok());
  const double frame = 640.0 * 512 * 8 / 115e6 * 1e3;
  EXPECT_GT(serial->frameMs, 7 * frame);
  auto direct = parallel::predict(f, r, scenario(parallel::Mode::SortLast, 8));
  ASSERT_TRUE(direct.ok());
  EXPECT_LT(direct->frameMs, serial->frameMs);
  // Sort-first sends colour strips only: a frame of colour into rank 0 at most.
  auto strips = parallel::predict(f, r, scenario(parallel::Mode::SortFirst, 8));
  ASSERT_TRUE(strips.ok());
  EXPECT_LT(strips->bytesSent, 640.0 * 512 * 4 * 1.01);
}

TEST(ScalingModel, HybridWithOneGroupIsSortLastAndWithOneRankPerGroupNearlySortFirst) {
  const auto trace = syntheticTrace(3);
  const parallel::RenderRates r = parallel::fitRates(trace);
  for (const parallel::TraceFrame& f : trace) {
    for (const int n : {2, 3, 6}) {
      for (const auto c : {parallel::CompositorId::serial, parallel::CompositorId::directSend,
                           parallel::CompositorId::binarySwap, parallel::CompositorId::radixK}) {
        EXPECT_DOUBLE_EQ(frameMs(f, r, scenario(parallel::Mode::Hybrid, n, 1, c)),
                         frameMs(f, r, scenario(parallel::Mode::SortLast, n, 1, c)))
            << n << " ranks";
      }
      // G = N: each group composites alone (an accumulator pass) before the strips' assembly.
      const double hybrid = frameMs(f, r, scenario(parallel::Mode::Hybrid, n, n));
      const double sortFirst = frameMs(f, r, scenario(parallel::Mode::SortFirst, n));
      EXPECT_GE(hybrid, sortFirst);
      EXPECT_LT(hybrid, sortFirst * 1.2) << n << " ranks";
    }
  }
}

TEST(ScalingModel, RefusesWhatCannotRun) {
  const auto trace = syntheticTrace(1);
  const parallel::RenderRates r = parallel::fitRates(trace);
  for (const parallel::Scenario& s : {scenario(parallel::Mode::Hybrid, 6, 4), scenario(parallel::Mode::Hybrid, 3, 0),
                                      scenario(parallel::Mode::Single, 2), scenario(parallel::Mode::SortLast, 0)}) {
    EXPECT_FALSE(parallel::predict(trace[0], r, s).ok()) << parallel::describe(s);
  }
  parallel::TraceFrame empty = trace[0];
  empty.tiles.clear();
  EXPECT_TRUE(parallel::predict(empty, r, scenario(parallel::Mode::SortLast, 4)).ok())
      << "an empty set still composites";
}

TEST(ScalingModel, DescribesEachScenario) {
  EXPECT_EQ(parallel::describe(scenario(parallel::Mode::Hybrid, 6, 3, parallel::CompositorId::radixK)),
            "hybrid 6 (3x2) radix-k");
  EXPECT_EQ(parallel::describe(scenario(parallel::Mode::SortFirst, 4)), "sort-first 4");
  parallel::Scenario a = scenario(parallel::Mode::SortLast, 8);
  a.compositor.reset();
  EXPECT_EQ(parallel::describe(a), "sort-last 8 auto");
}

// A codec's figures: every message goes as its bytes over the ratio, and the
// coding costs its CPU time per uncoded MB; raw figures are the default.
TEST(ScalingModel, ACodecScalesTheBytesSentAndAddsItsCodingTime) {
  const auto trace = syntheticTrace(2);
  const parallel::RenderRates r = parallel::fitRates(trace);
  const parallel::TraceFrame& f = trace[1];
  for (const auto c : {parallel::CompositorId::serial, parallel::CompositorId::directSend,
                       parallel::CompositorId::binarySwap, parallel::CompositorId::radixK}) {
    const parallel::Scenario raw = scenario(parallel::Mode::SortLast, 4, 1, c);
    parallel::Scenario coded = raw;
    coded.codec = {"lz4", 4.0, 0.5, 0.25};
    auto a = parallel::predict(f, r, raw), b = parallel::predict(f, r, coded);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_NEAR(b->bytesSent, a->bytesSent / 4.0, a->bytesSent * 0.01) << parallel::describe(coded);
    EXPECT_LT(b->frameMs, a->frameMs) << "a quarter of the bytes at 115 MB/s for cheap coding";
    EXPECT_DOUBLE_EQ(b->drawMs, a->drawMs);
    // Coding that costs more than the link saves: slower than raw.
    parallel::Scenario slow = raw;
    slow.codec = {"zstd", 1.1, 50.0, 50.0};
    auto s = parallel::predict(f, r, slow);
    ASSERT_TRUE(s.ok());
    EXPECT_GT(s->frameMs, a->frameMs) << parallel::describe(slow);
  }
  // Sort-first's strips too.
  parallel::Scenario strips = scenario(parallel::Mode::SortFirst, 4);
  auto a = parallel::predict(f, r, strips);
  strips.codec = {"rle64", 2.0, -1, -1};
  auto b = parallel::predict(f, r, strips);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NEAR(b->bytesSent, a->bytesSent / 2.0, a->bytesSent * 0.01);
  EXPECT_EQ(parallel::describe(strips), "sort-first 4 rle64");
}
