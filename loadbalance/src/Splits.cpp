#include <loadbalance/Balancer.h>

#include <algorithm>
#include <cmath>

namespace loadbalance {

std::vector<int> equalBounds(int length, int ranks) {
  std::vector<int> bounds(std::size_t(ranks) + 1);
  for (int k = 0; k <= ranks; ++k) {
    bounds[std::size_t(k)] = int((long long)k * length / ranks);
  }
  return bounds;
}

std::vector<int> equalCostBounds(const std::vector<double>& cumulative, int ranks) {
  const int length = int(cumulative.size()) - 1;
  const double total = cumulative.back();
  if (!(total > 0)) {
    return equalBounds(length, ranks);
  }
  std::vector<int> bounds{0};
  int u = 0;
  for (int k = 1; k < ranks; ++k) {
    const double target = total * k / ranks;
    while (u < length && cumulative[std::size_t(u) + 1] < target) {
      ++u;
    }
    // The cut lies in unit u: take the nearer of its two edges.
    const int cut =
        u < length && target - cumulative[std::size_t(u)] > cumulative[std::size_t(u) + 1] - target ? u + 1 : u;
    bounds.push_back(std::max(cut, bounds.back()));
  }
  bounds.push_back(length);
  return bounds;
}

std::vector<double> cumulativeCost(const Frame& frame, const std::function<double(const Tile&)>& cost) {
  const int length = std::max(frame.length, 0);
  // A difference array of each tile's cost per unit: O(tiles + units).
  std::vector<double> step(std::size_t(length) + 1, 0.0);
  for (const Tile& t : frame.tiles) {
    const int b = std::clamp(t.begin, 0, length), e = std::clamp(t.end, 0, length);
    const double c = e > b ? cost(t) : 0.0;
    if (c > 0) {
      const double perUnit = c / (e - b);
      step[std::size_t(b)] += perUnit;
      step[std::size_t(e)] -= perUnit;
    }
  }
  std::vector<double> cumulative(std::size_t(length) + 1, 0.0);
  double density = 0;
  for (int u = 0; u < length; ++u) {
    density = std::max(0.0, density + step[std::size_t(u)]); // rounding never makes a unit negative
    cumulative[std::size_t(u) + 1] = cumulative[std::size_t(u)] + density;
  }
  return cumulative;
}

std::vector<double> cumulativeTriangles(const Frame& frame) {
  return cumulativeCost(frame, [](const Tile& t) { return t.triangles; });
}

int minimumUnits(int length, int ranks, double minShare) {
  if (ranks < 1 || length < ranks) {
    return 0;
  }
  return std::max(1, int(std::floor(std::clamp(minShare, 0.0, 1.0) * length / ranks)));
}

std::vector<int> withMinimumShare(std::vector<int> bounds, int length, double minShare) {
  const int ranks = int(bounds.size()) - 1;
  if (ranks < 1) {
    return equalBounds(std::max(length, 0), 1);
  }
  length = std::max(length, 0);
  const int least = minimumUnits(length, ranks, minShare);
  bounds.front() = 0;
  bounds.back() = length;
  for (int k = 1; k < ranks; ++k) {
    bounds[std::size_t(k)] = std::clamp(bounds[std::size_t(k)], bounds[std::size_t(k) - 1] + least, length);
  }
  for (int k = ranks - 1; k >= 1; --k) {
    bounds[std::size_t(k)] = std::min(bounds[std::size_t(k)], bounds[std::size_t(k) + 1] - least);
  }
  return bounds;
}

double drawnOf(const Tile& t, int a, int b, bool columns) {
  const int overlap = std::min(t.end, b) - std::max(t.begin, a);
  if (overlap <= 0) {
    return 0;
  }
  return columns ? t.triangles : t.triangles * overlap / (t.end - t.begin);
}

double imbalance(const std::vector<double>& values) {
  double sum = 0, most = 0;
  for (const double v : values) {
    sum += v;
    most = std::max(most, v);
  }
  return sum > 0 ? most / (sum / double(values.size())) : 1.0;
}

RankReport combined(std::span<const RankReport> reports) {
  RankReport out;
  if (reports.empty()) {
    return out;
  }
  out.slowdown = 0;
  bool unlimited = false;
  for (const RankReport& r : reports) {
    out.renderMs = std::max(out.renderMs, r.renderMs);
    out.fetchMs = std::max(out.fetchMs, r.fetchMs);
    out.drawMs = std::max(out.drawMs, r.drawMs);
    out.triangles += r.triangles;
    out.pixels += r.pixels;
    out.bytesLoaded += r.bytesLoaded;
    out.tilesLoaded += r.tilesLoaded;
    out.capacityTiles += r.capacityTiles;
    unlimited = unlimited || r.capacityTiles <= 0;
    out.slowdown += r.slowdown / double(reports.size());
    out.resident.insert(out.resident.end(), r.resident.begin(), r.resident.end());
  }
  if (unlimited) {
    out.capacityTiles = 0;
  }
  std::sort(out.resident.begin(), out.resident.end());
  out.resident.erase(std::unique(out.resident.begin(), out.resident.end()), out.resident.end());
  return out;
}

} // namespace loadbalance
