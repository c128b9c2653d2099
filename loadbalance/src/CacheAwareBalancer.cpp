#include "MinMaxSplit.h"
#include "Strategies.h"

#include <algorithm>
#include <cmath>

namespace loadbalance {

namespace {

// A rank's rate (ms per unit of draw cost) and the tiles its cache holds (0: unlimited).
struct RankCost {
  double rate, capacity;
};

// Each rank's rates damped toward last frame's report: draw ms per unit
// of what its part was priced at (lastPredicted, else its triangles and
// fill), fetch ms per tile loaded.
void learnRates(const Frame& frame, int ranks, double fill, double damping, const std::vector<double>& lastPredicted,
                std::vector<double>& msPerTriangle, std::vector<double>& msPerFetch) {
  const bool predicted = lastPredicted.size() == std::size_t(ranks);
  damping = std::clamp(damping, 0.0, 1.0);
  auto update = [&](double& rate, double ms, double count) {
    if (count > 0 && std::isfinite(ms) && ms > 0 && std::isfinite(count)) {
      const double now = ms / count;
      rate = rate > 0 ? damping * rate + (1 - damping) * now : now;
    }
  };
  for (int k = 0; k < ranks; ++k) {
    const RankReport& r = frame.ranks[std::size_t(k)];
    update(msPerTriangle[std::size_t(k)], r.drawMs,
           predicted ? lastPredicted[std::size_t(k)] : r.triangles + fill * r.pixels);
    update(msPerFetch[std::size_t(k)], r.fetchMs, r.tilesLoaded);
  }
}

// The draw rate of a rank not measured yet: the mean of the measured ones.
double fallbackRate(const std::vector<double>& msPerTriangle) {
  double known = 0;
  int measured = 0;
  for (const double r : msPerTriangle) {
    known += r;
    measured += r > 0 ? 1 : 0;
  }
  return measured > 0 ? known / measured : 1e-4; // ~10M triangles/s until measured
}

// What a part of a frame costs each rank, and what it fetches: per rank,
// the sums over its part's tiles of the fetch ms of those it does not hold
// (missing), of all (all) and the bytes of those it does not hold
// (unheld); count sums the tiles.
struct PartCosts {
  int ranks;
  const std::vector<RankCost>& costs;
  const DrawCost& triangles;
  const Overlap& count;
  const std::vector<Overlap>& missing;
  const std::vector<Overlap>& all;
  const std::vector<Overlap>& unheld;

  // What a part costs this frame, and what it costs once settled: its
  // rank then holds what its cache can (a part larger than the cache is
  // fetched again each frame).
  double of(int k, int a, int b, bool settled) const {
    const RankCost& c = costs[std::size_t(k)];
    const bool overflows = c.capacity > 0 && count.of(a, b) > c.capacity;
    const double fetch = overflows ? all[std::size_t(k)].of(a, b) : settled ? 0.0 : missing[std::size_t(k)].of(a, b);
    return c.rate * triangles.of(a, b) + fetch;
  }

  // The cost of the slowest rank's part of b.
  double slowest(const std::vector<int>& b, bool settled) const {
    double worst = 0;
    for (int k = 0; k < ranks; ++k) {
      worst = std::max(worst, of(k, b[std::size_t(k)], b[std::size_t(k) + 1], settled));
    }
    return worst;
  }

  // The sum over the ranks of what their parts of b would fetch: bytes, or ms.
  double fetched(const std::vector<int>& b, bool ms) const {
    double sum = 0;
    for (int k = 0; k < ranks; ++k) {
      const Overlap& o = ms ? missing[std::size_t(k)] : unheld[std::size_t(k)];
      sum += o.of(b[std::size_t(k)], b[std::size_t(k) + 1]);
    }
    return sum;
  }
};

// Each rank's rate and capacity, with its sums over `frame`'s tiles
// (PartCosts) assigned into missing, all and unheld.
std::vector<RankCost> priceRanks(const Frame& frame, int ranks, bool reported, const std::vector<double>& msPerTriangle,
                                 const std::vector<double>& msPerFetch, double fallback, std::vector<Overlap>& missing,
                                 std::vector<Overlap>& all, std::vector<Overlap>& unheld) {
  std::vector<RankCost> costs;
  missing.resize(std::size_t(ranks));
  all.resize(std::size_t(ranks));
  unheld.resize(std::size_t(ranks));
  for (int k = 0; k < ranks; ++k) {
    const double fetchRate = msPerFetch[std::size_t(k)];
    auto fetch = [&](const Tile& t) { return frame.fetch.ms(std::max(t.bytes, 0.0), fetchRate); };
    static const std::vector<std::uint64_t> none;
    const std::vector<std::uint64_t>& held = reported ? frame.ranks[std::size_t(k)].resident : none;
    const double capacity = reported ? frame.ranks[std::size_t(k)].capacityTiles : 0.0;
    auto lacks = [&](const Tile& t) { return reported && !std::binary_search(held.begin(), held.end(), t.key); };
    costs.push_back(RankCost{msPerTriangle[std::size_t(k)] > 0 ? msPerTriangle[std::size_t(k)] : fallback,
                             std::isfinite(capacity) ? std::max(capacity, 0.0) : 0.0});
    missing[std::size_t(k)].assign(frame, [&](const Tile& t) { return lacks(t) ? fetch(t) : 0.0; });
    all[std::size_t(k)].assign(frame, fetch);
    unheld[std::size_t(k)].assign(frame, [&](const Tile& t) { return lacks(t) ? std::max(t.bytes, 0.0) : 0.0; });
  }
  return costs;
}

// Whether a is less than b beyond rounding.
bool fewer(double a, double b) { return a < b - 1e-9 * (1 + std::abs(b)); }

// Ranges: the split that reads the fewest bytes among those near the
// fastest (bounds), near being two bounds on every part. This frame,
// within `margin` of the fastest split's slowest rank; once settled (its
// rank holding what its cache can), within `margin` of the best settled
// split's (or no slower than the fastest split is then). The second keeps
// a split that saves reads from staying forever: a move's read is paid
// once, a slower split's excess every frame. Last frame's bounds (kept)
// stay where they read no more.
void readLessInRanges(const PartCosts& parts, int length, int least, double margin, const std::vector<int>& kept,
                      double fastestReads, std::vector<int>& bounds) {
  const int ranks = parts.ranks;
  const std::vector<int> settledBounds =
      minMaxBounds(length, ranks, least, [&](int k, int a, int b) { return parts.of(k, a, b, true); });
  const double now = margin * parts.slowest(bounds, false);
  const double settled = std::max(margin * parts.slowest(settledBounds, true), parts.slowest(bounds, true));
  // A part's cost against both bounds: at most 1 where it meets them.
  auto near = [&](int k, int a, int b) {
    return std::max(parts.of(k, a, b, false) / now, parts.of(k, a, b, true) / settled);
  };
  auto within = [&](const std::vector<int>& b) {
    for (int k = 0; k < ranks; ++k) {
      if (near(k, b[std::size_t(k)], b[std::size_t(k) + 1]) > 1) {
        return false;
      }
    }
    return true;
  };
  if (now > 0 && settled > 0) {
    if (const std::vector<int> thrifty = leastFetchBounds(length, ranks, least, 1.0, near, parts.unheld);
        thrifty.size() == bounds.size() && fewer(parts.fetched(thrifty, false), fastestReads)) {
      bounds = thrifty;
    }
    if (!kept.empty() && fewer(parts.fetched(kept, false), fastestReads) &&
        !fewer(parts.fetched(bounds, false), parts.fetched(kept, false)) && within(kept)) {
      bounds = kept;
    }
  }
}

// Moving costs reads: each tile moved to a rank that lacks it is a read
// there (and an eviction), while the model's rates are noisy
// (doc/balancing.md), so a split near the fastest (bounds) that reads
// less wins. Where everything is resident, the fastest stays.
void readLess(const Frame& frame, const PartCosts& parts, int length, int least, const BalancerOptions& options,
              std::vector<int>& bounds) {
  const double margin = 1 + std::max(options.hysteresis, 0.0);
  const std::vector<int> kept = frame.bounds.size() == std::size_t(parts.ranks) + 1
                                    ? withMinimumShare(frame.bounds, length, options.minShare)
                                    : std::vector<int>{};
  if (frame.columns) {
    // Strips: last frame's bounds stay while they fetch less and their
    // slowest rank is within `hysteresis` of the fastest split's. (The
    // least-read split, as ranges take it, made sort-first slower out of
    // core for few fewer bytes: doc/balancing.md, 2026-12-23.)
    if (!kept.empty() && fewer(parts.fetched(kept, true), parts.fetched(bounds, true)) &&
        parts.slowest(kept, false) <= margin * parts.slowest(bounds, false)) {
      bounds = kept;
    }
  } else if (const double fastestReads = parts.fetched(bounds, false); fastestReads > 0) {
    readLessInRanges(parts, length, least, margin, kept, fastestReads, bounds);
  }
}

// The ranks' draw rates, in rank order.
std::vector<double> ratesOf(const std::vector<RankCost>& costs) {
  std::vector<double> rates;
  rates.reserve(costs.size());
  for (const RankCost& c : costs) {
    rates.push_back(c.rate);
  }
  return rates;
}

} // namespace

// Each rank's cost is what it would spend: lod-aware's cost of its part
// (measured costs included) at its own measured speed (ms per unit of that
// cost), plus, for each tile it does not hold, its measured fetch cost (the
// storage model's until it has fetched). With measured costs a rank's
// speed and its tiles' corrections learn from the same time: the speed
// from its ratio to its prediction, the tiles from what the speed it was
// priced at leaves. The contiguous parts (in rank order) that make the
// slowest rank fastest are found exactly (minMaxBounds).
std::vector<int> CacheAwareBalancer::split(const Frame& frame, int ranks) {
  const int length = std::max(frame.length, 0);
  const bool reported = frame.ranks.size() == std::size_t(ranks);
  const double fill = fill_.of(frame, ranks);
  msPerTriangle_.resize(std::size_t(ranks), 0.0);
  msPerFetch_.resize(std::size_t(ranks), 0.0);
  // What the last parts cost in the units their rates priced them at (the
  // corrected costs), before the corrections learn from them.
  const std::vector<double> lastPredicted =
      options_.measuredCosts && reported ? correction_.predicted() : std::vector<double>{};
  if (options_.measuredCosts && reported) {
    correction_.learn(frame.ranks);
  }
  if (reported) {
    learnRates(frame, ranks, fill, options_.damping, lastPredicted, msPerTriangle_, msPerFetch_);
  }
  const double fallback = fallbackRate(msPerTriangle_);

  const Frame costed = options_.measuredCosts ? correction_.corrected(frame) : frame;
  const DrawCost triangles(costed, options_.wholeShare, fill);
  count_.assign(frame, [](const Tile&) { return 1.0; });
  const std::vector<RankCost> costs =
      priceRanks(frame, ranks, reported, msPerTriangle_, msPerFetch_, fallback, missing_, all_, unheld_);
  const PartCosts parts{ranks, costs, triangles, count_, missing_, all_, unheld_};
  const int least = minimumUnits(length, ranks, options_.minShare);
  std::vector<int> bounds = withMinimumShare(
      minMaxBounds(length, ranks, least, [&](int k, int a, int b) { return parts.of(k, a, b, false); }), length,
      options_.minShare);
  if (reported) {
    readLess(frame, parts, length, least, options_, bounds);
  }
  if (options_.measuredCosts) {
    correction_.remember(costed, bounds, partsOf(costed, bounds, options_.wholeShare, fill), ratesOf(costs));
  }
  return bounds;
}

} // namespace loadbalance
