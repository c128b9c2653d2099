// The exact splits lod-aware and cache-aware share (loadbalance/src/MinMaxSplit.h),
// against every split of small frames.
#include "MinMaxSplit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <limits>
#include <random>
#include <vector>

namespace {

using loadbalance::Frame;
using loadbalance::Overlap;

// Tiles over `length` units, some spanning several (as sort-first's
// columns), in order, with random triangles and bytes.
Frame randomFrame(std::mt19937& rng, int length) {
  std::uniform_int_distribution<int> span(1, 4);
  std::uniform_real_distribution<double> value(1, 10);
  Frame f;
  f.length = length;
  for (int u = 0; u < length;) {
    const int e = std::min(length, u + span(rng));
    loadbalance::Tile t;
    t.key = f.tiles.size();
    t.begin = std::max(0, u - (span(rng) == 1 ? 1 : 0)); // some overlap their neighbour
    t.end = e;
    t.triangles = value(rng);
    t.bytes = value(rng);
    f.tiles.push_back(t);
    u = e;
  }
  return f;
}

// Every split of `length` into `ranks` parts at least `least` wide, in rank order.
void eachSplit(int length, int ranks, int least, const std::function<void(const std::vector<int>&)>& visit) {
  std::vector<int> b(std::size_t(ranks) + 1, 0);
  b.back() = length;
  std::function<void(int)> place = [&](int k) {
    if (k == ranks) {
      visit(b);
      return;
    }
    for (int e = b[std::size_t(k) - 1] + least; e + least * (ranks - k) <= length; ++e) {
      b[std::size_t(k)] = e;
      place(k + 1);
    }
  };
  if (ranks == 1) {
    visit(b);
  } else {
    place(1);
  }
}

TEST(LeastFetchBounds, FindsTheSplitThatFetchesLeastWithinTheLimitAsEverySplitDoes) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 60; ++trial) {
    const int length = 8 + trial % 9, ranks = 2 + trial % 3, least = trial % 4 == 0 ? 0 : 1 + trial % 2;
    const Frame f = randomFrame(rng, length);
    const Overlap draw(f, [](const loadbalance::Tile& t) { return t.triangles; });
    std::vector<Overlap> fetch;
    std::vector<double> rate;
    std::bernoulli_distribution held(0.5);
    for (int k = 0; k < ranks; ++k) {
      std::vector<bool> has(f.tiles.size());
      for (std::size_t i = 0; i < has.size(); ++i) {
        has[i] = held(rng);
      }
      fetch.emplace_back(f, [has](const loadbalance::Tile& t) { return has[t.key] ? 0.0 : t.bytes; });
      rate.push_back(std::uniform_real_distribution<double>(0.5, 2)(rng));
    }
    auto cost = [&](int k, int a, int b) {
      return rate[std::size_t(k)] * draw.of(a, b) + fetch[std::size_t(k)].of(a, b);
    };
    auto largest = [&](const std::vector<int>& b) {
      double worst = 0;
      for (int k = 0; k < ranks; ++k) {
        worst = std::max(worst, cost(k, b[std::size_t(k)], b[std::size_t(k) + 1]));
      }
      return worst;
    };
    auto fetched = [&](const std::vector<int>& b) {
      double sum = 0;
      for (int k = 0; k < ranks; ++k) {
        sum += fetch[std::size_t(k)].of(b[std::size_t(k)], b[std::size_t(k) + 1]);
      }
      return sum;
    };
    const std::vector<int> fastest = loadbalance::minMaxBounds(length, ranks, least, cost);
    double bestLargest = std::numeric_limits<double>::infinity();
    eachSplit(length, ranks, least,
              [&](const std::vector<int>& b) { bestLargest = std::min(bestLargest, largest(b)); });
    EXPECT_NEAR(largest(fastest), bestLargest, 1e-6 * bestLargest) << "trial " << trial;

    const double limit = 1.2 * bestLargest;
    double leastFetch = std::numeric_limits<double>::infinity();
    eachSplit(length, ranks, least, [&](const std::vector<int>& b) {
      if (largest(b) <= limit) {
        leastFetch = std::min(leastFetch, fetched(b));
      }
    });
    const std::vector<int> thrifty = loadbalance::leastFetchBounds(length, ranks, least, limit, cost, fetch);
    ASSERT_EQ(thrifty.size(), std::size_t(ranks) + 1) << "trial " << trial;
    EXPECT_EQ(thrifty.front(), 0);
    EXPECT_EQ(thrifty.back(), length);
    for (int k = 0; k < ranks; ++k) {
      EXPECT_GE(thrifty[std::size_t(k) + 1] - thrifty[std::size_t(k)], least) << "trial " << trial << " rank " << k;
    }
    EXPECT_LE(largest(thrifty), limit * (1 + 1e-12)) << "trial " << trial;
    EXPECT_NEAR(fetched(thrifty), leastFetch, 1e-9) << "trial " << trial;
    EXPECT_LE(fetched(thrifty), fetched(fastest) + 1e-9) << "trial " << trial;
  }
}

TEST(LeastFetchBounds, IsEmptyWhenNoSplitMeetsTheLimit) {
  Frame f;
  f.length = 4;
  for (int u = 0; u < 4; ++u) {
    f.tiles.push_back(loadbalance::Tile{std::uint64_t(u), 1.0, u, u + 1, 1.0, 0.0});
  }
  const Overlap draw(f, [](const loadbalance::Tile& t) { return t.triangles; });
  const std::vector<Overlap> fetch(2, Overlap(f, [](const loadbalance::Tile&) { return 0.0; }));
  auto cost = [&](int, int a, int b) { return draw.of(a, b); };
  EXPECT_TRUE(loadbalance::leastFetchBounds(4, 2, 1, 1.5, cost, fetch).empty()) << "two parts of 4 cost at least 2";
  EXPECT_EQ(loadbalance::leastFetchBounds(4, 2, 1, 2.0, cost, fetch), (std::vector<int>{0, 2, 4}));
}

TEST(MinMaxBounds, IsExactWhereDenseUnitsForceAPartToItsNarrowestWidth) {
  // A few units far dearer than the rest and parts at least 3-5 units
  // wide: "each rank in turn as much as fits" puts a bound just before a
  // dense unit and leaves the next part no width to take it in, so the
  // exact search (its windows of starts) decides. Per-rank rates make the
  // ranks unequal.
  std::mt19937 rng(29);
  for (int trial = 0; trial < 300; ++trial) {
    const int length = 12 + trial % 11, ranks = 2 + trial % 3, least = std::min(3 + trial % 3, length / ranks);
    Frame f;
    f.length = length;
    std::bernoulli_distribution dense(0.15);
    std::uniform_real_distribution<double> value(1, 2);
    for (int u = 0; u < length; ++u) {
      f.tiles.push_back(loadbalance::Tile{std::uint64_t(u), dense(rng) ? 40 * value(rng) : value(rng), u, u + 1});
    }
    const Overlap draw(f, [](const loadbalance::Tile& t) { return t.triangles; });
    std::vector<double> rate(static_cast<std::size_t>(ranks));
    for (double& r : rate) {
      r = std::uniform_real_distribution<double>(0.5, 2)(rng);
    }
    auto cost = [&](int k, int a, int b) { return rate[std::size_t(k)] * draw.of(a, b); };
    auto largest = [&](const std::vector<int>& b) {
      double worst = 0;
      for (int k = 0; k < ranks; ++k) {
        worst = std::max(worst, cost(k, b[std::size_t(k)], b[std::size_t(k) + 1]));
      }
      return worst;
    };
    double best = std::numeric_limits<double>::infinity();
    eachSplit(length, ranks, least, [&](const std::vector<int>& b) { best = std::min(best, largest(b)); });
    const std::vector<int> bounds = loadbalance::minMaxBounds(length, ranks, least, cost);
    ASSERT_EQ(bounds.size(), std::size_t(ranks) + 1) << "trial " << trial;
    EXPECT_EQ(bounds.front(), 0);
    EXPECT_EQ(bounds.back(), length);
    for (int k = 0; k < ranks; ++k) {
      EXPECT_GE(bounds[std::size_t(k) + 1] - bounds[std::size_t(k)], least) << "trial " << trial << " rank " << k;
    }
    EXPECT_NEAR(largest(bounds), best, 1e-6 * best) << "trial " << trial;
  }
}

} // namespace
