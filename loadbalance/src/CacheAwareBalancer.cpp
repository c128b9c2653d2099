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
  const Overlap count(frame, [](const Tile&) { return 1.0; });
  struct RankCost {
    double rate, capacity;
    Overlap missing, all;
  };
  std::vector<RankCost> costs;
  for (int k = 0; k < ranks; ++k) {
    const double fetchRate = msPerFetch_[std::size_t(k)];
    auto fetch = [&](const Tile& t) { return frame.fetch.ms(std::max(t.bytes, 0.0), fetchRate); };
    static const std::vector<std::uint64_t> none;
    const std::vector<std::uint64_t>& held = reported ? frame.ranks[std::size_t(k)].resident : none;
    const double capacity = reported ? frame.ranks[std::size_t(k)].capacityTiles : 0.0;
    auto missing = [&](const Tile& t) {
      return reported && !std::binary_search(held.begin(), held.end(), t.key) ? fetch(t) : 0.0;
    };
    costs.push_back(RankCost{msPerTriangle_[std::size_t(k)] > 0 ? msPerTriangle_[std::size_t(k)] : fallback,
                             std::isfinite(capacity) ? std::max(capacity, 0.0) : 0.0, Overlap(frame, missing),
                             Overlap(frame, fetch)});
  }
  auto cost = [&](int k, int a, int b) {
    const RankCost& c = costs[std::size_t(k)];
    const double fetch = c.capacity > 0 && count.of(a, b) > c.capacity ? c.all.of(a, b) : c.missing.of(a, b);
    return c.rate * triangles.of(a, b) + fetch;
  };
  const int least = minimumUnits(length, ranks, options_.minShare);
  std::vector<int> bounds = withMinimumShare(minMaxBounds(length, ranks, least, cost), length, options_.minShare);
  // Hysteresis: where moving costs fetches, last frame's bounds stay while
  // the model puts them within `hysteresis` of the best, so noise in the
  // measured rates does not move tiles (each move is a fetch on the rank
  // that gains the tile). Where everything is resident, nothing is saved.
  if (frame.bounds.size() == std::size_t(ranks) + 1) {
    const std::vector<int> kept = withMinimumShare(frame.bounds, length, options_.minShare);
    auto slowest = [&](const std::vector<int>& b) {
      double worst = 0;
      for (int k = 0; k < ranks; ++k) {
        worst = std::max(worst, cost(k, b[std::size_t(k)], b[std::size_t(k) + 1]));
      }
      return worst;
    };
    auto fetches = [&](const std::vector<int>& b) {
      double sum = 0;
      for (int k = 0; k < ranks; ++k) {
        sum += costs[std::size_t(k)].missing.of(b[std::size_t(k)], b[std::size_t(k) + 1]);
      }
      return sum;
    };
    if (fetches(bounds) > fetches(kept) &&
        slowest(kept) <= (1 + std::max(options_.hysteresis, 0.0)) * slowest(bounds)) {
      bounds = kept;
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
