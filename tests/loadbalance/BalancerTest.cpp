// The balancers on the simulator: valid splits always, each strategy's
// defining property, convergence without oscillation.

#include <loadbalance/Balancer.h>
#include <loadbalance/FillFit.h>
#include <loadbalance/RenderingSet.h>
#include <loadbalance/Simulator.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <string>

namespace {

using loadbalance::Balancer;
using loadbalance::BalancerOptions;
using loadbalance::Frame;
using loadbalance::makeBalancer;
using loadbalance::SimulatedCluster;
using loadbalance::SimulatedStep;
using loadbalance::Simulator;
using loadbalance::Tile;

std::unique_ptr<Balancer> make(std::string_view name) {
  auto b = makeBalancer(name);
  EXPECT_TRUE(b.ok()) << name;
  return std::move(*b);
}

// A sort-last set of `count` tiles, one unit each: tile i has triangles(i) and pixels(i).
Frame unitTiles(int count, double (*triangles)(int), double (*pixels)(int)) {
  Frame frame;
  frame.length = count;
  for (int i = 0; i < count; ++i) {
    Tile t;
    t.key = std::uint64_t(i);
    t.begin = i;
    t.end = i + 1;
    t.triangles = triangles(i);
    t.pixels = pixels(i);
    frame.tiles.push_back(t);
  }
  return frame;
}

// A sort-last set of 100 tiles of 1000 triangles whose first ten fill most of the screen.
Frame nearField() {
  return unitTiles(
      100, [](int) { return 1000.0; }, [](int i) { return i < 10 ? 50000.0 : 1000.0; });
}

// lod-aware with a fill weight, and its costs corrected by measurement or
// not; its strips pay every tile they meet whole, as the simulator's strips
// draw them (the default whole share, 0.25, is llvmpipe's: Balancer.h).
std::unique_ptr<Balancer> lodAware(double fillWeight, bool measuredCosts = true) {
  loadbalance::BalancerOptions options;
  options.fillWeight = fillWeight;
  options.measuredCosts = measuredCosts;
  options.wholeShare = 1;
  auto b = makeBalancer("lod-aware", options);
  EXPECT_TRUE(b.ok());
  return std::move(*b);
}

SimulatedCluster cluster(std::vector<double> slowdown, std::size_t cacheTiles = 0) {
  SimulatedCluster c;
  c.slowdown = std::move(slowdown);
  c.cacheTiles = cacheTiles;
  c.fetch = {8.0, 140e3, 16}; // the HDD model: 8 ms per read, 140 MB/s, 16 tiles a read
  return c;
}

// What a part draws: every tile it meets, whole.
double triangles(const std::vector<Tile>& tiles, int a, int b) {
  double sum = 0;
  for (const Tile& t : tiles) {
    sum += std::max(t.begin, a) < std::min(t.end, b) ? t.triangles : 0.0;
  }
  return sum;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

class EveryBalancer : public ::testing::TestWithParam<std::string> {};

TEST_P(EveryBalancer, SplitsAreValidWithNoEmptyShareAtEveryRankCount) {
  for (const int n : {1, 2, 3, 5, 6, 7}) {
    auto balancer = make(GetParam());
    std::vector<double> slowdown(std::size_t(n), 1.0);
    slowdown.back() = 3.0; // one slow rank pulls hard on the shares
    Simulator sim(cluster(slowdown, 300));
    for (int f = 0; f < 30; ++f) {
      const bool strips = f % 2 == 1;
      const int length = strips ? 1280 : 400 + 37 * f;
      const auto tiles = strips ? loadbalance::syntheticStrips(std::uint64_t(f) * 50, 600, 1280, std::uint32_t(f))
                                : loadbalance::syntheticSet(std::uint64_t(f) * 50, length, std::uint32_t(f));
      const SimulatedStep s = sim.step(*balancer, tiles, length, strips);
      ASSERT_EQ(s.bounds.size(), std::size_t(n) + 1);
      EXPECT_EQ(s.bounds.front(), 0);
      EXPECT_EQ(s.bounds.back(), length);
      for (int k = 0; k < n; ++k) {
        EXPECT_GE(s.bounds[std::size_t(k) + 1] - s.bounds[std::size_t(k)], loadbalance::minimumUnits(length, n, 0.1))
            << GetParam() << " rank " << k << " of " << n << ", frame " << f;
        EXPECT_GT(s.bounds[std::size_t(k) + 1], s.bounds[std::size_t(k)]);
      }
    }
  }
}

TEST_P(EveryBalancer, FewerUnitsThanRanksStillPartitionTheAxis) {
  auto balancer = make(GetParam());
  Simulator sim(cluster({1, 1, 1, 1, 1}));
  for (const int length : {0, 1, 3}) {
    const SimulatedStep s = sim.step(*balancer, loadbalance::syntheticSet(0, length, 1), length);
    ASSERT_EQ(s.bounds.size(), 6u);
    EXPECT_EQ(s.bounds.front(), 0);
    EXPECT_EQ(s.bounds.back(), length);
    EXPECT_TRUE(std::is_sorted(s.bounds.begin(), s.bounds.end()));
  }
}

TEST_P(EveryBalancer, IgnoresNonFiniteAndNegativeReports) {
  auto balancer = make(GetParam());
  Frame frame;
  frame.length = 100;
  frame.tiles = loadbalance::syntheticSet(0, 100, 3);
  frame.bounds = {0, 50, 100};
  frame.ranks.resize(2);
  frame.ranks[0].renderMs = std::nan("");
  frame.ranks[0].drawMs = -5;
  frame.ranks[1].renderMs = -1;
  frame.ranks[1].drawMs = std::numeric_limits<double>::infinity();
  frame.ranks[1].triangles = 10;
  const std::vector<int> b = balancer->split(frame, 2);
  ASSERT_EQ(b.size(), 3u);
  EXPECT_EQ(b[0], 0);
  EXPECT_EQ(b[2], 100);
  EXPECT_GE(b[1], 5);
  EXPECT_LE(b[1], 95);
}

INSTANTIATE_TEST_SUITE_P(Balancers, EveryBalancer,
                         ::testing::Values("static", "time-based", "lod-aware", "cache-aware"));

TEST(Balancers, UnknownNameIsAnErrorListingTheValidOnes) {
  auto b = makeBalancer("equalizer");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().find("equalizer"), std::string::npos);
  for (const std::string_view name : loadbalance::balancerNames()) {
    EXPECT_NE(b.error().find(std::string(name)), std::string::npos) << name;
  }
}

TEST(StaticBalancer, GivesEqualPartsWhateverTheLoad) {
  auto balancer = make("static");
  Simulator sim(cluster({1, 4, 1}));
  for (int f = 0; f < 5; ++f) {
    const SimulatedStep s = sim.step(*balancer, loadbalance::syntheticSet(0, 300, 7), 300);
    EXPECT_EQ(s.bounds, (std::vector<int>{0, 100, 200, 300}));
  }
}

TEST(LodAwareBalancer, GivesEqualTrianglesWithinOneTileAndNoLag) {
  auto balancer = make("lod-aware");
  for (const int n : {2, 3, 6}) {
    const auto tiles = loadbalance::syntheticSet(0, 500, 11);
    Frame frame;
    frame.length = 500;
    frame.tiles = tiles;
    const std::vector<int> b = balancer->split(frame, n);
    const double total = triangles(tiles, 0, 500);
    const double largest = std::max_element(tiles.begin(), tiles.end(), [](const Tile& x, const Tile& y) {
                             return x.triangles < y.triangles;
                           })->triangles;
    for (int k = 0; k < n; ++k) {
      EXPECT_NEAR(triangles(tiles, b[std::size_t(k)], b[std::size_t(k) + 1]), total / n, largest) << n;
    }
    // No history: last frame's bounds and times change nothing.
    frame.bounds = loadbalance::equalBounds(500, n);
    frame.ranks.assign(std::size_t(n), loadbalance::RankReport{});
    frame.ranks[0].renderMs = 1000;
    EXPECT_EQ(balancer->split(frame, n), b);
  }
}

TEST(LodAwareBalancer, SplitsStripsWhereTheScreenHoldsEqualTriangles) {
  auto balancer = lodAware(BalancerOptions::kAutoFill, false); // strips that pay each tile they meet whole
  const auto tiles = loadbalance::syntheticStrips(0, 800, 1280, 5);
  Frame frame;
  frame.length = 1280;
  frame.columns = true;
  frame.tiles = tiles;
  const std::vector<int> b = balancer->split(frame, 4);
  // Each strip draws every tile it meets: tiles across a bound count twice.
  std::vector<double> perStrip;
  perStrip.reserve(4);
  for (int k = 0; k < 4; ++k) {
    perStrip.push_back(triangles(tiles, b[std::size_t(k)], b[std::size_t(k) + 1]));
  }
  EXPECT_LT(loadbalance::imbalance(perStrip), 1.03);
  EXPECT_LT(
      loadbalance::imbalance(perStrip),
      0.9 * [&] { // well below equal widths'
        std::vector<double> equal;
        equal.reserve(4);
        for (int k = 0; k < 4; ++k) {
          equal.push_back(triangles(tiles, 320 * k, 320 * (k + 1)));
        }
        return loadbalance::imbalance(equal);
      }());
}

// With a fill weight a tile costs its triangles plus that many a pixel of
// its screen rectangle: the near field's few large tiles weigh as much as
// the horizon's many small ones.
TEST(LodAwareBalancer, WeighsFillByTheTilesScreenPixelsWhenAsked) {
  Frame frame = nearField();
  EXPECT_EQ(lodAware(0)->split(frame, 4), (std::vector<int>{0, 25, 50, 75, 100})) << "triangles alone";
  const std::vector<int> b = lodAware(0.1)->split(frame, 4);
  auto cost = [&](int a, int e) {
    double sum = 0;
    for (int i = a; i < e; ++i) {
      sum += frame.tiles[std::size_t(i)].triangles + 0.1 * frame.tiles[std::size_t(i)].pixels;
    }
    return sum;
  };
  const double mean = cost(0, 100) / 4;
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(cost(b[std::size_t(k)], b[std::size_t(k) + 1]), mean, 6000) << "rank " << k; // one near tile
  }
  EXPECT_LT(b[1], 10) << "rank 0 holds part of the near field only";
}

// A tile that cannot be split sets the slowest rank's cost; the other
// ranks then share the rest evenly instead of the first ones taking all
// that fits and the last ones being left a tile each.
TEST(LodAwareBalancer, ATileThatSetsTheSlowestCostLeavesTheOthersEven) {
  // Tile 30: as much as 40 others, with 30 on either side.
  const Frame frame = unitTiles(
      61, [](int i) { return i == 30 ? 40000.0 : 1000.0; }, [](int) { return 0.0; });
  // The big tile alone, and the 30 tiles on each side split over the
  // ranks on that side as evenly as they divide (taking all that fits
  // would give 30, 40, 29 and 1 tile's worth at 4 ranks).
  const std::map<int, std::vector<double>> expected = {{2, {30000, 70000}}, // the big tile goes with one side
                                                       {4, {15000, 15000, 30000, 40000}},
                                                       {6, {10000, 10000, 10000, 15000, 15000, 40000}}};
  for (const auto& [n, sizes] : expected) {
    const std::vector<int> b = lodAware(0)->split(frame, n);
    std::vector<double> sorted(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
      sorted[std::size_t(k)] = triangles(frame.tiles, b[std::size_t(k)], b[std::size_t(k) + 1]);
    }
    std::sort(sorted.begin(), sorted.end());
    std::vector<double> want = sizes;
    std::sort(want.begin(), want.end());
    for (int k = 0; k < n; ++k) {
      EXPECT_NEAR(sorted[std::size_t(k)], want[std::size_t(k)], 1000) << n << " ranks, part " << k;
    }
    EXPECT_DOUBLE_EQ(sorted.back(), want.back()) << n << " ranks: the least largest part";
  }
}

// Sort-last tiles in parts (frameOf's `parts`): a range may end inside a
// tile, so the tile that set the slowest part above is shared, and every
// rank comes within a part of that tile of an even share, in the split and
// in the simulated frames (where each rank draws its part of a cut tile).
TEST(LodAwareBalancer, TilesInPartsShareTheTileThatSetTheSlowestCost) {
  // Tile 60 of 121: a quarter of the set, one and a half even shares at 6 ranks.
  auto frameIn = [](int parts) {
    Frame frame;
    frame.length = 121 * parts;
    for (int i = 0; i < 121; ++i) {
      frame.tiles.push_back(Tile{std::uint64_t(i), i == 60 ? 25000.0 : 625.0, i * parts, (i + 1) * parts, 0, 0});
    }
    return frame;
  };
  constexpr int kParts = 16;
  const double total = 100000, part = 25000.0 / kParts;
  const Frame whole = frameIn(1), cut = frameIn(kParts);
  for (const int n : {2, 4, 6}) {
    const std::vector<double> drawn = loadbalance::drawnTriangles(cut, lodAware(0, false)->split(cut, n));
    double sum = 0;
    for (const double d : drawn) {
      sum += d;
      EXPECT_NEAR(d, total / n, part) << n << " ranks";
    }
    EXPECT_NEAR(sum, total, 1e-6) << n << " ranks: each triangle once";
  }
  const std::vector<double> wholeTiles = loadbalance::drawnTriangles(whole, lodAware(0, false)->split(whole, 6));
  EXPECT_GE(*std::max_element(wholeTiles.begin(), wholeTiles.end()), 25000) << "whole, the tile is a part alone";
  for (const bool measured : {false, true}) {
    auto balancer = lodAware(0, measured);
    Simulator sim(cluster({1, 1, 1, 1, 1, 1}));
    for (int f = 0; f < 8; ++f) {
      const SimulatedStep step = sim.step(*balancer, cut.tiles, cut.length);
      if (f > 0) { // frame 0 also fetches every tile
        EXPECT_LT(step.imbalance, 1 + 1.5 * part / (total / 6)) << (measured ? "measured" : "model") << ", frame " << f;
      }
    }
  }
}

// Evening the parts never gives up the least largest one: against every
// split of small random sets (parts at least `least` tiles wide, which
// forces ranks to take tiles and makes feasibility jump as a bound moves).
TEST(LodAwareBalancer, EvenPartsKeepTheLeastLargestPartOfEverySplit) {
  std::mt19937 random(7);
  std::uniform_int_distribution<int> heavy(0, 4), light(1, 3);
  for (int trial = 0; trial < 400; ++trial) {
    const int ranks = 2 + trial % 4, length = ranks * 2 + int(random() % 8);
    std::vector<double> costs(static_cast<std::size_t>(length));
    for (double& c : costs) {
      c = heavy(random) == 0 ? 20.0 + 30.0 * light(random) : double(light(random));
    }
    const Frame frame = [&] {
      Frame f;
      f.length = length;
      for (int i = 0; i < length; ++i) {
        f.tiles.push_back(Tile{std::uint64_t(i), costs[std::size_t(i)], i, i + 1, 0, 0});
      }
      return f;
    }();
    loadbalance::BalancerOptions options;
    options.fillWeight = 0;
    options.minShare = 0.99; // at least floor(0.99 * length / ranks) >= 1 tiles a part
    const int least = loadbalance::minimumUnits(length, ranks, options.minShare);
    auto balancer = makeBalancer("lod-aware", options);
    ASSERT_TRUE(balancer.ok());
    const std::vector<int> b = (*balancer)->split(frame, ranks);
    double largest = 0;
    for (int k = 0; k < ranks; ++k) {
      ASSERT_GE(b[std::size_t(k) + 1] - b[std::size_t(k)], least) << "trial " << trial;
      largest = std::max(largest, triangles(frame.tiles, b[std::size_t(k)], b[std::size_t(k) + 1]));
    }
    // The best any split does, by trying them all.
    double best = std::numeric_limits<double>::infinity();
    std::vector<int> bounds(static_cast<std::size_t>(ranks) + 1, 0);
    bounds.back() = length;
    std::function<void(int, double)> tryFrom = [&](int k, double worst) {
      if (worst >= best) {
        return;
      }
      if (k == ranks - 1) {
        if (length - bounds[std::size_t(k)] >= least) {
          best = std::min(best, std::max(worst, triangles(frame.tiles, bounds[std::size_t(k)], length)));
        }
        return;
      }
      for (int e = bounds[std::size_t(k)] + least; e <= length - least * (ranks - 1 - k); ++e) {
        bounds[std::size_t(k) + 1] = e;
        tryFrom(k + 1, std::max(worst, triangles(frame.tiles, bounds[std::size_t(k)], e)));
      }
    };
    tryFrom(0, 0);
    EXPECT_NEAR(largest, best, 1e-6 * best) << "trial " << trial << ", " << ranks << " ranks, " << length << " tiles";
  }
}

TEST(LodAwareBalancer, SpreadsAStripsFillOverTheTilesColumns) {
  // Ten tiles side by side, 100 columns each: the left five 100 pixels high, the right five 900.
  Frame frame;
  frame.length = 1000;
  frame.columns = true;
  for (int i = 0; i < 10; ++i) {
    Tile t;
    t.key = std::uint64_t(i);
    t.begin = 100 * i;
    t.end = 100 * (i + 1);
    t.triangles = 1000;
    t.pixels = 100.0 * (i < 5 ? 100 : 900);
    frame.tiles.push_back(t);
  }
  EXPECT_NEAR(lodAware(0)->split(frame, 2)[1], 500, 1);
  // Weight 0.1: left tiles 2000, right tiles 10000; half of 60000 is at column 700.
  EXPECT_NEAR(lodAware(0.1)->split(frame, 2)[1], 700, 15);
}

TEST(TimeBasedBalancer, MovesHalfWayWithTheDefaultDamping) {
  auto balancer = make("time-based");
  Frame frame;
  frame.length = 1000;
  frame.bounds = {0, 500, 1000};
  frame.ranks.resize(2);
  frame.ranks[0].renderMs = 30; // rank 0 took 3x as long for the same width
  frame.ranks[1].renderMs = 10;
  // Even time: rank 0 should have 1/3 of its old part's time... 20 ms each:
  // 20 / (30 / 500) = 333 units; half way from 500: 417.
  const std::vector<int> b = balancer->split(frame, 2);
  EXPECT_NEAR(b[1], 417, 1);
}

TEST(TimeBasedBalancer, SeesDrawingButNotDataLoading) {
  // Rank 0 spent 30 ms, 20 of them waiting for tiles: Equalizer times its
  // drawing (10 ms, as rank 1's), so the split stays.
  auto balancer = make("time-based");
  Frame frame;
  frame.length = 1000;
  frame.bounds = {0, 500, 1000};
  frame.ranks.resize(2);
  frame.ranks[0].renderMs = 30;
  frame.ranks[0].fetchMs = 20;
  frame.ranks[1].renderMs = 10;
  EXPECT_EQ(balancer->split(frame, 2), (std::vector<int>{0, 500, 1000}));
}

TEST(TimeBasedBalancer, ConvergesOnUnequalRanksWithoutOscillating) {
  for (const int n : {2, 3, 5}) {
    auto balancer = make("time-based");
    std::vector<double> slowdown(std::size_t(n), 1.0);
    slowdown[1] = 2.0;
    Simulator sim(cluster(slowdown));
    const auto tiles = loadbalance::syntheticSet(0, 2000, 3); // the same frame again: a still camera
    std::vector<int> previous;
    int reversals = 0, lastSign = 0;
    SimulatedStep s;
    for (int f = 0; f < 40; ++f) {
      s = sim.step(*balancer, tiles, 2000);
      if (!previous.empty()) {
        const int move = s.bounds[1] - previous[1];
        const int sign = (move > 0) - (move < 0);
        reversals += sign != 0 && lastSign != 0 && sign != lastSign ? 1 : 0;
        lastSign = sign != 0 ? sign : lastSign;
      }
      previous = s.bounds;
    }
    // Converged to even times (within a tile or two of a dense cluster).
    EXPECT_LT(s.imbalance, 1.05) << n;
    EXPECT_LE(reversals, 3) << n;
  }
}

TEST(CacheAwareBalancer, EqualsLodAwareWhenRanksAreEqualAndHoldEverything) {
  auto cache = make("cache-aware");
  auto lod = make("lod-aware");
  Simulator simCache(cluster({1, 1, 1}));
  Simulator simLod(cluster({1, 1, 1}));
  const auto tiles = loadbalance::syntheticSet(0, 900, 9);
  SimulatedStep a, b;
  for (int f = 0; f < 6; ++f) { // the caches fill in the first frames
    a = simCache.step(*cache, tiles, 900);
    b = simLod.step(*lod, tiles, 900);
  }
  for (std::size_t k = 0; k < a.bounds.size(); ++k) {
    EXPECT_NEAR(a.bounds[k], b.bounds[k], 2) << k;
  }
  EXPECT_LT(a.imbalance, 1.02);
}

TEST(CacheAwareBalancer, ChargesEachRankItsOwnMeasuredFetchCost) {
  // Nothing is resident anywhere; rank 1 measured a tile's fetch at 10x rank 0's.
  auto balancer = make("cache-aware");
  Frame frame;
  frame.length = 200;
  frame.tiles = loadbalance::syntheticSet(0, 200, 1);
  for (Tile& t : frame.tiles) {
    t.triangles = 1000;
  }
  frame.bounds = {0, 100, 200};
  frame.ranks.resize(2);
  for (int k = 0; k < 2; ++k) {
    frame.ranks[std::size_t(k)].triangles = 1e5;
    frame.ranks[std::size_t(k)].drawMs = 10; // 1e-4 ms per triangle each: 0.1 ms a tile
    frame.ranks[std::size_t(k)].tilesLoaded = 100;
    frame.ranks[std::size_t(k)].fetchMs = k == 0 ? 50 : 500; // 0.5 and 5 ms a tile
  }
  const std::vector<int> b = balancer->split(frame, 2);
  // Even cost: 0.6 a = 5.1 (200 - a): a = 179.
  EXPECT_NEAR(b[1], 179, 2);
}

TEST(CacheAwareBalancer, DoesNotChaseNoiseInTheMeasuredRates) {
  // A still frame whose per-rank times carry +-3 % noise, each rank holding
  // only its own part: once settled, cache-aware's bounds stay put (each
  // move would be a fetch).
  auto moves = [](double hysteresis) {
    loadbalance::BalancerOptions options;
    options.hysteresis = hysteresis;
    auto balancer = std::move(makeBalancer("cache-aware", options).value());
    Frame frame;
    frame.length = 1000;
    frame.tiles = loadbalance::syntheticSet(0, 1000, 6);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> noise(0.97, 1.03);
    int count = 0;
    std::vector<int> bounds;
    for (int f = 0; f < 40; ++f) {
      const std::vector<int> next = balancer->split(frame, 3);
      count += f >= 10 && next != bounds ? 1 : 0;
      bounds = next;
      frame.bounds = bounds;
      frame.ranks.assign(3, loadbalance::RankReport{});
      for (int k = 0; k < 3; ++k) {
        const double t = triangles(frame.tiles, bounds[std::size_t(k)], bounds[std::size_t(k) + 1]);
        frame.ranks[std::size_t(k)].triangles = t;
        frame.ranks[std::size_t(k)].drawMs = 1e-4 * t * noise(rng);
        frame.ranks[std::size_t(k)].renderMs = frame.ranks[std::size_t(k)].drawMs;
        for (int u = bounds[std::size_t(k)]; u < bounds[std::size_t(k) + 1]; ++u) {
          frame.ranks[std::size_t(k)].resident.push_back(frame.tiles[std::size_t(u)].key);
        }
      }
    }
    return count;
  };
  EXPECT_EQ(moves(0.05), 0);
  EXPECT_GT(moves(0.0), 10) << "without hysteresis the noise moves the bounds";
}

TEST(CacheAwareBalancer, ReadsNothingWhereTheSettledSplitWouldGainLessThanTheHysteresis) {
  // Two equal ranks, 100 equal tiles; rank 0 holds tiles [0, held), rank 1
  // the rest, and last frame's bounds are not known. The fastest split
  // this frame is near the middle, and reads the tiles between it and
  // `held` on the rank that lacks them.
  auto split = [](int held) {
    auto balancer = make("cache-aware");
    Frame frame;
    frame.length = 100;
    frame.tiles = loadbalance::syntheticSet(0, 100, 1);
    frame.ranks.resize(2);
    for (Tile& t : frame.tiles) {
      t.triangles = 1000;
      t.bytes = 50e3; // 0.1 ms a tile by the default model: a tenth of drawing it
    }
    for (int k = 0; k < 2; ++k) {
      frame.ranks[std::size_t(k)].triangles = 5e4;
      frame.ranks[std::size_t(k)].drawMs = 50; // 1 ms a tile
      for (int u = k == 0 ? 0 : held; u < (k == 0 ? held : 100); ++u) {
        frame.ranks[std::size_t(k)].resident.push_back(frame.tiles[std::size_t(u)].key);
      }
      std::sort(frame.ranks[std::size_t(k)].resident.begin(), frame.ranks[std::size_t(k)].resident.end());
    }
    return balancer->split(frame, 2);
  };
  // 52 / 48 is 4 % slower than 50 / 50 once settled, within 5 %: it stays.
  EXPECT_EQ(split(52)[1], 52);
  EXPECT_EQ(split(48)[1], 48);
  // 60 / 40 is 20 % slower: the bound moves, to where this frame's reads
  // leave the slowest rank least (rank 1 reads what it gains).
  const int moved = split(60)[1];
  EXPECT_GE(moved, 50);
  EXPECT_LE(moved, 52);
}

TEST(CacheAwareBalancer, BalancesAnUnequalClusterThatLodAwareDoesNot) {
  auto cache = make("cache-aware");
  auto lod = lodAware(BalancerOptions::kAutoFill, false); // the model alone: blind to speed
  Simulator simCache(cluster({1, 2, 1, 1}));
  Simulator simLod(cluster({1, 2, 1, 1}));
  std::vector<double> withCache, withLod;
  for (int f = 0; f < 30; ++f) {
    const auto tiles = loadbalance::syntheticSet(0, 1600, 4);
    withCache.push_back(simCache.step(*cache, tiles, 1600).imbalance);
    withLod.push_back(simLod.step(*lod, tiles, 1600).imbalance);
  }
  EXPECT_LT(median(withCache), 1.05);
  EXPECT_GT(median(withLod), 1.3); // 2 / mean(1, 2, 1, 1) = 1.6 when the parts are equal
}

// A set whose tiles cost what their triangles say except a band of them
// (overdraw the model cannot see), 3x as much.
double hiddenCost(const Tile& t) { return (t.key % 1000 >= 300 && t.key % 1000 < 420) ? 3.0 : 1.0; }

TEST(LodAwareBalancer, MeasuredCostsFindWhatTheModelMissesAndHoldStill) {
  SimulatedCluster equal = cluster({1, 1, 1, 1, 1, 1});
  equal.costFactor = hiddenCost;
  // Sort-last, the camera moving: the set slides by 5 tiles a frame.
  auto ranges = [&](bool measured) {
    auto b = lodAware(0, measured);
    Simulator sim(equal);
    std::vector<double> imbalance;
    for (int f = 0; f < 40; ++f) {
      const SimulatedStep s = sim.step(*b, loadbalance::syntheticSet(std::uint64_t(f) * 5, 1000, 6), 1000);
      if (f >= 10) {
        imbalance.push_back(s.imbalance);
      }
    }
    return median(imbalance);
  };
  EXPECT_GT(ranges(false), 1.25) << "the model alone cannot see the band";
  EXPECT_LT(ranges(true), 1.06);
  // Sort-first on a still camera: strips learn the band's columns, then keep still.
  auto strips = [&](bool measured, int* reversals) {
    auto b = lodAware(0, measured);
    SimulatedCluster c = cluster({1, 1, 1, 1});
    c.costFactor = [](const Tile& t) { return t.begin >= 300 && t.end <= 500 ? 3.0 : 1.0; };
    Simulator sim(c);
    const std::vector<Tile> set = loadbalance::syntheticStrips(0, 400, 1000, 9);
    std::vector<double> imbalance;
    std::vector<int> last;
    int lastMove = 0;
    *reversals = 0;
    for (int f = 0; f < 40; ++f) {
      const SimulatedStep s = sim.step(*b, set, 1000, true);
      if (f >= 12) {
        imbalance.push_back(s.imbalance);
      }
      if (!last.empty()) { // the middle bound's direction of travel
        const int move = s.bounds[2] - last[2];
        if (move != 0 && lastMove != 0 && (move > 0) != (lastMove > 0)) {
          ++*reversals;
        }
        lastMove = move != 0 ? move : lastMove;
      }
      last = s.bounds;
    }
    return median(imbalance);
  };
  int reversalsModel = 0, reversals = 0;
  EXPECT_GT(strips(false, &reversalsModel), 1.2);
  EXPECT_LT(strips(true, &reversals), 1.06);
  EXPECT_LE(reversals, 3) << "no oscillation";
}

TEST(LodAwareBalancer, MeasuredCostsAlsoSeeASlowRank) {
  // What a rank measures is its tiles' cost at its speed: on a still set
  // the tiles a slow rank draws look dear, and the split gives it fewer.
  // This is the model's correction, not a speed estimate: a tile that
  // moves to a nominal rank is measured cheap again.
  auto measured = lodAware(BalancerOptions::kAutoFill, true);
  Simulator sim(cluster({1, 2, 1, 1}));
  std::vector<double> imbalance(30);
  for (double& i : imbalance) {
    i = sim.step(*measured, loadbalance::syntheticSet(0, 1600, 4), 1600).imbalance;
  }
  EXPECT_LT(median(imbalance), 1.1);
}

TEST(CacheAwareBalancer, KeepsPartsWhereTheDataIsAndLoadsLessThanTheOthers) {
  // A moving camera: every frame the set slides by 20 tiles along the Z
  // order, and each rank's cache holds a little more than its part.
  const int length = 1200;
  auto run = [&](std::string_view name, double& frameMs, double& bytes) {
    auto balancer = make(name);
    Simulator sim(cluster({1, 1, 1, 1}, 400));
    std::vector<double> times;
    bytes = 0;
    for (int f = 0; f < 40; ++f) {
      const SimulatedStep s = sim.step(*balancer, loadbalance::syntheticSet(std::uint64_t(f) * 20, length, 2), length);
      if (f >= 5) { // after the cold start
        times.push_back(s.frameMs);
        bytes += std::accumulate(s.bytesLoaded.begin(), s.bytesLoaded.end(), 0.0);
      }
    }
    frameMs = median(times);
  };
  double cacheMs = 0, cacheBytes = 0, lodMs = 0, lodBytes = 0, timeMs = 0, timeBytes = 0;
  run("cache-aware", cacheMs, cacheBytes);
  run("lod-aware", lodMs, lodBytes);
  run("time-based", timeMs, timeBytes);
  EXPECT_LT(cacheBytes, lodBytes);
  EXPECT_LT(cacheMs, lodMs);
  EXPECT_LT(cacheMs, timeMs);
}

} // namespace

namespace {

// Reports whose draw times are a x triangles + b x pixels + c, with noise.
std::vector<loadbalance::RankReport> drawnAs(double a, double b, double c, std::mt19937& rng, int ranks) {
  std::uniform_real_distribution<double> tri(2e4, 2e5), px(1e4, 1e6), noise(0.95, 1.05);
  std::vector<loadbalance::RankReport> reports(static_cast<std::size_t>(ranks));
  for (loadbalance::RankReport& r : reports) {
    r.triangles = tri(rng);
    r.pixels = px(rng);
    r.drawMs = (a * r.triangles + b * r.pixels + c) * noise(rng);
  }
  return reports;
}

} // namespace

TEST(FillFit, FindsTheWeightOfPixelsInTrianglesFromTheReports) {
  std::mt19937 rng(7);
  loadbalance::FillFit fit(0.1);
  fit.add(drawnAs(1e-4, 2e-5, 4.0, rng, 4));
  EXPECT_FALSE(fit.fitted()) << "4 samples are too few";
  EXPECT_EQ(fit.weight(), 0.1) << "the fallback meanwhile";
  for (int f = 0; f < 30; ++f) {
    fit.add(drawnAs(1e-4, 2e-5, 4.0, rng, 4));
  }
  ASSERT_TRUE(fit.fitted());
  EXPECT_NEAR(fit.weight(), 0.2, 0.03);
  // A frame of finite but absurd figures (another rank's) is left out, not
  // allowed to overflow the fit for the rest of the run.
  auto absurd = drawnAs(1e-4, 2e-5, 4.0, rng, 4);
  absurd[0].triangles = 1e300;
  absurd[1].drawMs = 1e300;
  const double before = fit.weight();
  fit.add(absurd);
  EXPECT_EQ(fit.weight(), before);
  // The machine changes (fill 5x dearer): old samples are forgotten.
  for (int f = 0; f < 200; ++f) {
    fit.add(drawnAs(1e-4, 1e-4, 4.0, rng, 4));
  }
  EXPECT_NEAR(fit.weight(), 1.0, 0.1);
}

TEST(FillFit, WhatAWholeFrameSharesDoesNotBendTheWeight) {
  // Frames differ in what every rank spends (the view, the frame's set):
  // here the frames with more triangles have a smaller shared cost, as a
  // turning camera's can. Only the ranks' differences inside a frame tell
  // a from b; a fit across frames would see triangles cost nothing.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> scale(0.5, 2.0);
  loadbalance::FillFit fit(0.1);
  for (int f = 0; f < 40; ++f) {
    const double g = scale(rng);
    auto reports = drawnAs(1e-4, 2e-5, 0.0, rng, 6);
    for (loadbalance::RankReport& r : reports) {
      r.drawMs += 1e-4 * (g - 1) * r.triangles; // the set's triangles grow with g ...
      r.triangles *= g;
      r.drawMs += 60 - 25 * g; // ... and the frame's shared cost falls
    }
    fit.add(reports);
  }
  ASSERT_TRUE(fit.fitted());
  EXPECT_NEAR(fit.weight(), 0.2, 0.03);
}

TEST(FillFit, KeepsTheFallbackWhenTheReportsCannotTellTrianglesFromPixels) {
  std::mt19937 rng(3);
  loadbalance::FillFit same(0.1), bad(0.1);
  for (int f = 0; f < 40; ++f) {
    auto reports = drawnAs(1e-4, 2e-5, 4.0, rng, 3);
    for (loadbalance::RankReport& r : reports) {
      r.pixels = 2 * r.triangles; // pixels always in proportion: a and b cannot be told apart
    }
    same.add(reports);
    reports[0].drawMs = std::nan("");
    reports[1].triangles = -1;
    bad.add(reports);
  }
  EXPECT_FALSE(same.fitted());
  EXPECT_EQ(same.weight(), 0.1);
  EXPECT_EQ(bad.weight(), 0.1);
}

TEST(LodAwareBalancer, AutoFillSplitsAsTheFittedWeightWould) {
  std::mt19937 rng(11);
  Frame frame = nearField();
  auto automatic = lodAware(BalancerOptions::kAutoFill, false); // these reports are not of its splits
  for (int f = 0; f < 40; ++f) {
    frame.ranks = drawnAs(1e-4, 5e-5, 2.0, rng, 4); // weight 0.5
    (void)automatic->split(frame, 4);
  }
  EXPECT_NEAR(automatic->fillWeight(), 0.5, 0.08);
  const std::vector<int> b = automatic->split(frame, 4);
  EXPECT_EQ(b, lodAware(automatic->fillWeight(), false)->split(frame, 4));
  EXPECT_LT(b[1], 5) << "at 0.5 a near tile weighs 26 far ones";
}
