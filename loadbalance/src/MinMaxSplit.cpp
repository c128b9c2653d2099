#include "MinMaxSplit.h"

#include <cmath>

#include <algorithm>

namespace loadbalance {

Overlap::Overlap(const Frame& frame, const std::function<double(const Tile&)>& value) {
  const int length = std::max(frame.length, 0);
  covering_.assign(std::size_t(length) + 1, 0.0);
  beginsHere_.assign(std::size_t(length) + 2, 0.0);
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
    covering_[std::size_t(u)] = std::max(0.0, cover);
    beginsHere_[std::size_t(u) + 1] = beginsHere_[std::size_t(u)] + begins[std::size_t(u)];
  }
}

double Overlap::of(int a, int b) const {
  return b <= a ? 0.0 : covering_[std::size_t(a)] + beginsHere_[std::size_t(b)] - beginsHere_[std::size_t(a) + 1];
}

DrawCost::DrawCost(const Frame& frame, double wholeShare, double fillWeight)
    : wholeShare_(std::clamp(wholeShare, 0.0, 1.0)),
      spread_(cumulativeCost(frame,
                             [&](const Tile& t) {
                               const double fill = std::isfinite(fillWeight) ? std::max(fillWeight, 0.0) : 0.0;
                               return (1 - wholeShare_) * std::max(t.triangles, 0.0) + fill * std::max(t.pixels, 0.0);
                             })),
      whole_(frame, [](const Tile& t) { return std::max(t.triangles, 0.0); }) {}

double DrawCost::of(int a, int b) const {
  if (b <= a) {
    return 0;
  }
  return wholeShare_ * whole_.of(a, b) + (spread_[std::size_t(b)] - spread_[std::size_t(a)]);
}

std::vector<int> minMaxBounds(int length, int ranks, int least, const std::function<double(int, int, int)>& cost) {
  // The largest b for rank k from unit a whose cost stays within `limit`
  // (at least a + least, and leaving `least` units to each rank after k).
  auto furthest = [&](int k, int a, double limit) {
    const int most = length - least * (ranks - 1 - k);
    int b = std::min(a + least, most);
    while (b < most && cost(k, a, b + 1) <= limit) {
      ++b;
    }
    return b;
  };
  // The slowest cost when ranks from `k` on, from unit `a`, each take in turn as much as fits in `limit`.
  auto greedyWorst = [&](int k, int a, double limit) {
    double worst = 0;
    for (; k + 1 < ranks; ++k) {
      const int b = furthest(k, a, limit);
      worst = std::max(worst, cost(k, a, b));
      a = b;
    }
    return std::max(worst, cost(ranks - 1, a, length));
  };
  double lo = 0, hi = 0;
  for (int k = 0; k < ranks; ++k) {
    hi = std::max(hi, cost(k, 0, length));
  }
  for (int i = 0; i < 48 && hi - lo > 1e-6 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (greedyWorst(0, 0, mid) <= mid ? hi : lo) = mid;
  }
  // hi is the least largest cost. Taking as much as fits would leave the
  // last ranks little when one part must cost hi anyway (a tile that
  // cannot be split). So each rank in turn takes the bound nearest an even
  // share of what is left, among those that keep the rest within hi; then
  // each bound moves to where its two parts cost most evenly, pass after
  // pass. Neither raises the largest cost above hi: the other parts even
  // out around it.
  const double limit = hi * (1 + 1e-9);
  std::vector<int> bounds{0};
  for (int k = 0, a = 0; k + 1 < ranks; ++k) {
    const int most = furthest(k, a, limit);
    // The first bound from which ranks k + 1 on still fit (the rest only shrinks as it grows).
    int lowest = std::min(a + least, most), top = most;
    while (lowest < top) {
      const int mid = lowest + (top - lowest) / 2;
      if (greedyWorst(k + 1, mid, limit) <= limit) {
        top = mid;
      } else {
        lowest = mid + 1;
      }
    }
    const double even = cost(k, a, length) / double(ranks - k);
    int b = lowest, high = most;
    while (b < high) {
      const int mid = b + (high - b) / 2;
      if (cost(k, a, mid) >= even) {
        high = mid;
      } else {
        b = mid + 1;
      }
    }
    if (b > lowest && even - cost(k, a, b - 1) < cost(k, a, b) - even) {
      --b;
    }
    bounds.push_back(b);
    a = b;
  }
  bounds.push_back(length);
  for (int pass = 0; pass < 4 * ranks; ++pass) {
    bool moved = false;
    for (int k = 1; k < ranks; ++k) {
      const int a = bounds[std::size_t(k) - 1], c = bounds[std::size_t(k) + 1];
      // The first b (each part at least `least` wide) where the left part costs at least the right.
      const int lowest = a + least, highest = c - least;
      if (lowest > highest) {
        continue;
      }
      int b = lowest, top = highest;
      while (b < top) {
        const int mid = b + (top - b) / 2;
        if (cost(k - 1, a, mid) >= cost(k, mid, c)) {
          top = mid;
        } else {
          b = mid + 1;
        }
      }
      // It or the bound before it: whichever leaves the larger part less, then the parts nearer even.
      auto larger = [&](int x) { return std::max(cost(k - 1, a, x), cost(k, x, c)); };
      auto gap = [&](int x) { return std::abs(cost(k - 1, a, x) - cost(k, x, c)); };
      if (b > lowest && (larger(b - 1) < larger(b) || (larger(b - 1) == larger(b) && gap(b - 1) < gap(b)))) {
        --b;
      }
      const int now = bounds[std::size_t(k)];
      if (b != now && (larger(b) < larger(now) || (larger(b) == larger(now) && gap(b) < gap(now)))) {
        bounds[std::size_t(k)] = b;
        moved = true;
      }
    }
    if (!moved) {
      break;
    }
  }
  return bounds;
}

} // namespace loadbalance
