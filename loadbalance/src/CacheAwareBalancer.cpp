#include "MinMaxSplit.h"
#include "Strategies.h"

#include <algorithm>
#include <cmath>

namespace loadbalance {

// Each rank's cost is what it would spend: lod-aware's cost of its part
// (measured costs included) at its own measured speed (ms per unit of that
// cost), plus, for each tile it does not hold, its measured fetch cost (the
// storage model's until it has fetched). With measured costs a rank's
// speed and its tiles' corrections learn from the same time: the speed
// from its ratio to its prediction, the tiles from what the speed it was
// priced at leaves. The contiguous parts (in rank order) that make the
// slowest rank fastest are found exactly (minMaxBounds).
// NOLINTNEXTLINE(readability-function-size): over 120 lines, to split (doc/architecture.md)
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
  const bool predicted = lastPredicted.size() == std::size_t(ranks);
  if (options_.measuredCosts && reported) {
    correction_.learn(frame.ranks);
  }
  if (reported) {
    const double damping = std::clamp(options_.damping, 0.0, 1.0);
    auto update = [&](double& rate, double ms, double count) {
      if (count > 0 && std::isfinite(ms) && ms > 0 && std::isfinite(count)) {
        const double now = ms / count;
        rate = rate > 0 ? damping * rate + (1 - damping) * now : now;
      }
    };
    for (int k = 0; k < ranks; ++k) {
      const RankReport& r = frame.ranks[std::size_t(k)];
      update(msPerTriangle_[std::size_t(k)], r.drawMs,
             predicted ? lastPredicted[std::size_t(k)] : r.triangles + fill * r.pixels);
      update(msPerFetch_[std::size_t(k)], r.fetchMs, r.tilesLoaded);
    }
  }
  double known = 0;
  int measured = 0;
  for (const double r : msPerTriangle_) {
    known += r;
    measured += r > 0 ? 1 : 0;
  }
  const double fallback = measured > 0 ? known / measured : 1e-4; // ~10M triangles/s until measured

  const Frame costed = options_.measuredCosts ? correction_.corrected(frame) : frame;
  const DrawCost triangles(costed, options_.wholeShare, fill);
  count_.assign(frame, [](const Tile&) { return 1.0; });
  struct RankCost {
    double rate, capacity;
  };
  std::vector<RankCost> costs;
  missing_.resize(std::size_t(ranks));
  all_.resize(std::size_t(ranks));
  unheld_.resize(std::size_t(ranks));
  for (int k = 0; k < ranks; ++k) {
    const double fetchRate = msPerFetch_[std::size_t(k)];
    auto fetch = [&](const Tile& t) { return frame.fetch.ms(std::max(t.bytes, 0.0), fetchRate); };
    static const std::vector<std::uint64_t> none;
    const std::vector<std::uint64_t>& held = reported ? frame.ranks[std::size_t(k)].resident : none;
    const double capacity = reported ? frame.ranks[std::size_t(k)].capacityTiles : 0.0;
    auto lacks = [&](const Tile& t) { return reported && !std::binary_search(held.begin(), held.end(), t.key); };
    costs.push_back(RankCost{msPerTriangle_[std::size_t(k)] > 0 ? msPerTriangle_[std::size_t(k)] : fallback,
                             std::isfinite(capacity) ? std::max(capacity, 0.0) : 0.0});
    missing_[std::size_t(k)].assign(frame, [&](const Tile& t) { return lacks(t) ? fetch(t) : 0.0; });
    all_[std::size_t(k)].assign(frame, fetch);
    unheld_[std::size_t(k)].assign(frame, [&](const Tile& t) { return lacks(t) ? std::max(t.bytes, 0.0) : 0.0; });
  }
  // What a part costs this frame, and what it costs once settled: its
  // rank then holds what its cache can (a part larger than the cache is
  // fetched again each frame).
  auto costOf = [&](int k, int a, int b, bool settled) {
    const RankCost& c = costs[std::size_t(k)];
    const bool overflows = c.capacity > 0 && count_.of(a, b) > c.capacity;
    const double fetch = overflows ? all_[std::size_t(k)].of(a, b) : settled ? 0.0 : missing_[std::size_t(k)].of(a, b);
    return c.rate * triangles.of(a, b) + fetch;
  };
  auto cost = [&](int k, int a, int b) { return costOf(k, a, b, false); };
  const int least = minimumUnits(length, ranks, options_.minShare);
  std::vector<int> bounds = withMinimumShare(minMaxBounds(length, ranks, least, cost), length, options_.minShare);
  // Moving costs reads: each tile moved to a rank that lacks it is a read
  // there (and an eviction), while the model's rates are noisy
  // (doc/balancing.md), so a split near the fastest that reads less wins.
  // Where everything is resident, the fastest stays.
  if (reported) {
    auto slowest = [&](const std::vector<int>& b, bool settled) {
      double worst = 0;
      for (int k = 0; k < ranks; ++k) {
        worst = std::max(worst, costOf(k, b[std::size_t(k)], b[std::size_t(k) + 1], settled));
      }
      return worst;
    };
    // The sum over the ranks of what their parts of b would fetch: bytes, or ms.
    auto fetched = [&](const std::vector<int>& b, bool ms) {
      double sum = 0;
      for (int k = 0; k < ranks; ++k) {
        const Overlap& o = ms ? missing_[std::size_t(k)] : unheld_[std::size_t(k)];
        sum += o.of(b[std::size_t(k)], b[std::size_t(k) + 1]);
      }
      return sum;
    };
    auto fewer = [](double a, double b) { return a < b - 1e-9 * (1 + std::abs(b)); };
    const double margin = 1 + std::max(options_.hysteresis, 0.0);
    const std::vector<int> kept = frame.bounds.size() == std::size_t(ranks) + 1
                                      ? withMinimumShare(frame.bounds, length, options_.minShare)
                                      : std::vector<int>{};
    if (frame.columns) {
      // Strips: last frame's bounds stay while they fetch less and their
      // slowest rank is within `hysteresis` of the fastest split's. (The
      // least-read split, as ranges take it, made sort-first slower out of
      // core for few fewer bytes: doc/balancing.md, 2026-12-23.)
      if (!kept.empty() && fewer(fetched(kept, true), fetched(bounds, true)) &&
          slowest(kept, false) <= margin * slowest(bounds, false)) {
        bounds = kept;
      }
    } else if (const double fastestReads = fetched(bounds, false); fastestReads > 0) {
      // Ranges: the split that reads the fewest bytes among those near the
      // fastest, near being two bounds on every part. This frame, within
      // `hysteresis` of the fastest split's slowest rank; once settled (its
      // rank holding what its cache can), within `hysteresis` of the best
      // settled split's (or no slower than the fastest split is then). The
      // second keeps a split that saves reads from staying forever: a
      // move's read is paid once, a slower split's excess every frame.
      // Last frame's bounds stay where they read no more.
      const std::vector<int> settledBounds =
          minMaxBounds(length, ranks, least, [&](int k, int a, int b) { return costOf(k, a, b, true); });
      const double now = margin * slowest(bounds, false);
      const double settled = std::max(margin * slowest(settledBounds, true), slowest(bounds, true));
      // A part's cost against both bounds: at most 1 where it meets them.
      auto near = [&](int k, int a, int b) {
        return std::max(costOf(k, a, b, false) / now, costOf(k, a, b, true) / settled);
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
        if (const std::vector<int> thrifty = leastFetchBounds(length, ranks, least, 1.0, near, unheld_);
            thrifty.size() == bounds.size() && fewer(fetched(thrifty, false), fastestReads)) {
          bounds = thrifty;
        }
        if (!kept.empty() && fewer(fetched(kept, false), fastestReads) &&
            !fewer(fetched(bounds, false), fetched(kept, false)) && within(kept)) {
          bounds = kept;
        }
      }
    }
  }
  if (options_.measuredCosts) {
    std::vector<double> rates;
    rates.reserve(costs.size());
    for (const RankCost& c : costs) {
      rates.push_back(c.rate);
    }
    correction_.remember(costed, bounds, partsOf(costed, bounds, options_.wholeShare, fill), std::move(rates));
  }
  return bounds;
}

} // namespace loadbalance
