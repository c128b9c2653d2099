#include <loadbalance/Simulator.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace loadbalance {

Simulator::Simulator(SimulatedCluster cluster)
    : cluster_(std::move(cluster)), caches_(std::max<std::size_t>(cluster_.slowdown.size(), 1)) {
  if (cluster_.slowdown.empty()) {
    cluster_.slowdown = {1.0};
  }
}

SimulatedStep Simulator::step(Balancer& balancer, std::vector<Tile> tiles, int length, bool columns) {
  const int n = ranks();
  Frame frame;
  frame.length = length;
  frame.tiles = std::move(tiles);
  frame.columns = columns;
  frame.fetch = cluster_.fetch;
  if (!bounds_.empty() && length_ > 0) {
    for (const int b : bounds_) {
      frame.bounds.push_back(int(std::lround(double(b) * length / length_)));
    }
    frame.bounds.back() = length;
    frame.ranks = reports_;
    for (int k = 0; k < n; ++k) {
      std::vector<std::uint64_t>& held = frame.ranks[std::size_t(k)].resident;
      held.clear();
      for (const auto& [key, _] : caches_[std::size_t(k)].where) {
        held.push_back(key);
      }
      std::sort(held.begin(), held.end());
    }
  }
  SimulatedStep out;
  out.bounds = balancer.split(frame, n);
  out.renderMs.assign(std::size_t(n), 0.0);
  out.bytesLoaded.assign(std::size_t(n), 0.0);
  reports_.assign(std::size_t(n), RankReport{});
  for (int k = 0; k < n; ++k) {
    const int a = out.bounds[std::size_t(k)], b = out.bounds[std::size_t(k) + 1];
    RankReport& r = reports_[std::size_t(k)];
    Cache& cache = caches_[std::size_t(k)];
    double cost = 0; // in triangles
    for (const Tile& t : frame.tiles) {
      if (std::min(t.end, b) <= std::max(t.begin, a)) {
        continue;
      }
      const double drawn = drawnOf(t, a, b, columns); // a strip draws it whole (clipped to the strip)
      r.triangles += drawn;
      cost += drawn * (cluster_.costFactor ? cluster_.costFactor(t) : 1.0);
      auto it = cache.where.find(t.key);
      if (it == cache.where.end()) {
        r.fetchMs += cluster_.fetch.ms(t.bytes);
        r.bytesLoaded += t.bytes;
        r.tilesLoaded += 1;
        cache.order.push_front(t.key);
        cache.where[t.key] = cache.order.begin();
        if (cluster_.cacheTiles > 0 && cache.order.size() > cluster_.cacheTiles) {
          cache.where.erase(cache.order.back());
          cache.order.pop_back();
        }
      } else {
        cache.order.splice(cache.order.begin(), cache.order, it->second);
      }
    }
    r.drawMs = cost * cluster_.msPerTriangle * cluster_.slowdown[std::size_t(k)];
    r.renderMs = cluster_.fixedMs + r.drawMs + r.fetchMs;
    r.slowdown = cluster_.slowdown[std::size_t(k)];
    r.capacityTiles = double(cluster_.cacheTiles);
    out.renderMs[std::size_t(k)] = r.renderMs;
    out.bytesLoaded[std::size_t(k)] = r.bytesLoaded;
    out.frameMs = std::max(out.frameMs, r.renderMs);
  }
  out.imbalance = imbalance(out.renderMs);
  bounds_ = out.bounds;
  length_ = length;
  return out;
}

namespace {

// Triangles of a tile at position x in [0, 1): a base load plus a few dense clusters.
double density(double x, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> where(0.0, 1.0), width(0.02, 0.1), height(2.0, 8.0);
  double d = 1.0;
  for (int i = 0; i < 3; ++i) {
    const double c = where(rng), w = width(rng), h = height(rng);
    d += h * std::exp(-0.5 * (x - c) * (x - c) / (w * w));
  }
  return d;
}

} // namespace

std::vector<Tile> syntheticSet(std::uint64_t first, int count, std::uint32_t seed, double bytes) {
  std::vector<Tile> tiles;
  for (int i = 0; i < count; ++i) {
    Tile t;
    t.key = first + std::uint64_t(i);
    t.triangles = std::round(2000.0 * density((double(i) + 0.5) / count, seed));
    t.begin = i;
    t.end = i + 1;
    t.bytes = bytes;
    tiles.push_back(t);
  }
  return tiles;
}

std::vector<Tile> syntheticStrips(std::uint64_t first, int count, int width, std::uint32_t seed, double bytes) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> centre(0.0, 1.0), span(0.0, 1.0);
  std::vector<Tile> tiles;
  for (int i = 0; i < count; ++i) {
    const double c = centre(rng);
    // Most tiles are far (narrow on screen), a few are near (wide).
    const double w = std::max(2.0, width * 0.3 * std::pow(span(rng), 6.0));
    Tile t;
    t.key = first + std::uint64_t(i);
    t.begin = std::clamp(int(c * width - w / 2), 0, width - 1);
    t.end = std::clamp(int(c * width + w / 2), t.begin + 1, width);
    t.triangles = std::round(2000.0 * density(c, seed + 1));
    t.bytes = bytes;
    tiles.push_back(t);
  }
  return tiles;
}

} // namespace loadbalance
