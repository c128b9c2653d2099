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
  // Bounds giving each rank in turn as much as fits in `limit`; the slowest rank's cost in `worst`.
  auto greedy = [&](double limit, double& worst) {
    std::vector<int> bounds{0};
    worst = 0;
    int a = 0;
    for (int k = 0; k + 1 < ranks; ++k) {
      const int most = length - least * (ranks - 1 - k);
      int b = std::min(a + least, most);
      while (b < most && cost(k, a, b + 1) <= limit) {
        ++b;
      }
      worst = std::max(worst, cost(k, a, b));
      bounds.push_back(b);
      a = b;
    }
    worst = std::max(worst, cost(ranks - 1, a, length));
    bounds.push_back(length);
    return bounds;
  };
  double lo = 0, hi = 0;
  for (int k = 0; k < ranks; ++k) {
    hi = std::max(hi, cost(k, 0, length));
  }
  for (int i = 0; i < 48 && hi - lo > 1e-6 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    double worst = 0;
    greedy(mid, worst);
    (worst <= mid ? hi : lo) = mid;
  }
  double worst = 0;
  return greedy(hi, worst);
}

} // namespace loadbalance
