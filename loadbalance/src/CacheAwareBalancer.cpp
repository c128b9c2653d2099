#include "Strategies.h"

#include <algorithm>
#include <cmath>
#include <functional>

namespace loadbalance {

namespace {

// A sum over the tiles that meet units [a, b), b > a, in O(1): the tiles
// covering unit a, plus those beginning in (a, b).
struct Overlap {
  std::vector<double> covering;   // per unit: the sum over the tiles covering it
  std::vector<double> beginsHere; // running sum over units of the tiles beginning there
  Overlap(const Frame& frame, int length, const std::function<double(const Tile&)>& value)
      : covering(std::size_t(length) + 1, 0.0), beginsHere(std::size_t(length) + 2, 0.0) {
    std::vector<double> step(std::size_t(length) + 1, 0.0), begins(std::size_t(length) + 1, 0.0);
    for (const Tile& t : frame.tiles) {
      const int b = std::clamp(t.begin, 0, length), e = std::clamp(t.end, 0, length);
      const double v = e > b ? value(t) : 0.0;
      if (v > 0) {
        step[std::size_t(b)] += v;
        step[std::size_t(e)] -= v;
        begins[std::size_t(b)] += v;
      }
    }
    double cover = 0;
    for (int u = 0; u <= length; ++u) {
      cover += step[std::size_t(u)];
      covering[std::size_t(u)] = std::max(0.0, cover);
      beginsHere[std::size_t(u) + 1] = beginsHere[std::size_t(u)] + begins[std::size_t(u)];
    }
  }
  double of(int a, int b) const {
    return b <= a ? 0.0 : covering[std::size_t(a)] + beginsHere[std::size_t(b)] - beginsHere[std::size_t(a) + 1];
  }
};

// Rank k's cost of the units [a, b): its draw rate times the triangles
// there, plus the fetch cost of every tile there it does not hold; of every
// tile there when they are more than its RAM pool holds (an LRU pool
// scanned by a larger part keeps nothing).
struct RankCost {
  double rate = 0; // ms per triangle
  double capacity = 0;
  Overlap missing, all, count;
  double of(const std::vector<double>& triangles, int a, int b) const {
    if (b <= a) {
      return 0;
    }
    const double fetch = capacity > 0 && count.of(a, b) > capacity ? all.of(a, b) : missing.of(a, b);
    return rate * (triangles[std::size_t(b)] - triangles[std::size_t(a)]) + fetch;
  }
};

} // namespace

// Each rank's cost is what it would spend: the triangles at its own measured
// speed, plus, for each tile it does not hold, the storage model's fetch
// cost. The contiguous parts (in rank order) that make the slowest rank
// fastest are found exactly: for a time T, giving each rank in turn as many
// units as fit in T is the best any split can do for the ranks after it,
// so the least feasible T is found by bisection.
std::vector<int> CacheAwareBalancer::split(const Frame& frame, int ranks) {
  const int length = std::max(frame.length, 0);
  const bool reported = frame.ranks.size() == std::size_t(ranks);
  msPerTriangle_.resize(std::size_t(ranks), 0.0);
  msPerFetch_.resize(std::size_t(ranks), 0.0);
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
      update(msPerTriangle_[std::size_t(k)], r.drawMs, r.triangles);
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

  const std::vector<double> triangles = cumulativeTriangles(frame);

  const Overlap count(frame, length, [](const Tile&) { return 1.0; });
  std::vector<RankCost> costs;
  for (int k = 0; k < ranks; ++k) {
    const double fetchRate = msPerFetch_[std::size_t(k)];
    auto fetch = [&](const Tile& t) { return frame.fetch.ms(std::max(t.bytes, 0.0), fetchRate); };
    static const std::vector<std::uint64_t> none;
    const std::vector<std::uint64_t>& held = reported ? frame.ranks[std::size_t(k)].resident : none;
    const double capacity = reported ? frame.ranks[std::size_t(k)].capacityTiles : 0.0;
    costs.push_back(RankCost{msPerTriangle_[std::size_t(k)] > 0 ? msPerTriangle_[std::size_t(k)] : fallback,
                             std::isfinite(capacity) ? std::max(capacity, 0.0) : 0.0,
                             reported ? Overlap(frame, length,
                                                [&](const Tile& t) {
                                                  return std::binary_search(held.begin(), held.end(), t.key) ? 0.0
                                                                                                             : fetch(t);
                                                })
                                      : Overlap(frame, length, [](const Tile&) { return 0.0; }),
                             Overlap(frame, length, fetch), count});
  }

  const int least = minimumUnits(length, ranks, options_.minShare);
  // Bounds giving each rank in turn as much as fits in `limit`; the slowest rank's cost in `worst`.
  auto greedy = [&](double limit, double& worst) {
    std::vector<int> bounds{0};
    worst = 0;
    int a = 0;
    for (int k = 0; k + 1 < ranks; ++k) {
      const int most = length - least * (ranks - 1 - k);
      int b = std::min(a + least, most);
      while (b < most && costs[std::size_t(k)].of(triangles, a, b + 1) <= limit) {
        ++b;
      }
      worst = std::max(worst, costs[std::size_t(k)].of(triangles, a, b));
      bounds.push_back(b);
      a = b;
    }
    worst = std::max(worst, costs[std::size_t(ranks) - 1].of(triangles, a, length));
    bounds.push_back(length);
    return bounds;
  };
  double lo = 0, hi = 0;
  for (int k = 0; k < ranks; ++k) {
    hi = std::max(hi, costs[std::size_t(k)].of(triangles, 0, length));
  }
  for (int i = 0; i < 48 && hi - lo > 1e-6 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    double worst = 0;
    greedy(mid, worst);
    (worst <= mid ? hi : lo) = mid;
  }
  double worst = 0;
  return withMinimumShare(greedy(hi, worst), length, options_.minShare);
}

} // namespace loadbalance
