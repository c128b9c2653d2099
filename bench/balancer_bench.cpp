// parterra-balancer-bench: what one split costs rank 0 (the frame's
// `balance_ms`), per strategy, mode and rank count, on frames the size of
// the full-size runs: sort-last 250 tiles of 16 parts (4000 units), as N49
// at 1280x1024 selects, and sort-first 250 tiles over 1280 columns. Each
// frame carries last frame's bounds and reports: every rank holds its
// last part's tiles but a tenth of the set, new this frame, is held by
// none, so cache-aware weighs reads as it does when the camera moves.

#include <loadbalance/Balancer.h>
#include <loadbalance/RenderingSet.h>
#include <loadbalance/Simulator.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <string>
#include <vector>

namespace {

constexpr int kTiles = 250, kParts = 16, kWidth = 1280;

loadbalance::Frame frameFor(bool strips, int ranks) {
  using loadbalance::Tile;
  loadbalance::Frame f;
  f.columns = strips;
  f.tiles = strips ? loadbalance::syntheticStrips(1, kTiles, kWidth, 7) : loadbalance::syntheticSet(1, kTiles, 7);
  if (!strips) {
    for (Tile& t : f.tiles) {
      t.begin *= kParts;
      t.end *= kParts;
    }
  }
  f.length = strips ? kWidth : kTiles * kParts;
  for (Tile& t : f.tiles) {
    t.pixels = 40.0 * (t.end - t.begin);
  }
  f.bounds = loadbalance::equalBounds(f.length, ranks);
  const std::vector<double> drawn = loadbalance::drawnTriangles(f, f.bounds);
  for (int k = 0; k < ranks; ++k) {
    loadbalance::RankReport r;
    const int a = f.bounds[std::size_t(k)], b = f.bounds[std::size_t(k) + 1];
    for (const Tile& t : f.tiles) {
      const bool fresh = t.key % 10 == 0; // new this frame: no rank holds it
      if (!fresh && std::min(t.end, b) > std::max(t.begin, a)) {
        r.resident.push_back(t.key);
        r.pixels += t.pixels;
      }
    }
    std::sort(r.resident.begin(), r.resident.end());
    r.triangles = drawn[std::size_t(k)];
    r.drawMs = 1e-4 * r.triangles * (1 + 0.1 * k);
    r.tilesLoaded = 10;
    r.fetchMs = 40 + 5.0 * k;
    r.bytesLoaded = 10 * 40e3;
    r.renderMs = r.drawMs + r.fetchMs;
    r.capacityTiles = kTiles;
    f.ranks.push_back(std::move(r));
  }
  return f;
}

void split(benchmark::State& state, const std::string& name, bool strips) {
  const int ranks = int(state.range(0));
  auto balancer = loadbalance::makeBalancer(name);
  if (!balancer) {
    state.SkipWithError(balancer.error().c_str());
    return;
  }
  const loadbalance::Frame frame = frameFor(strips, ranks);
  for (auto _ : state) {
    benchmark::DoNotOptimize((*balancer)->split(frame, ranks));
  }
  state.counters["units"] = frame.length;
}

} // namespace

int main(int argc, char** argv) {
  for (const std::string_view name : loadbalance::balancerNames()) {
    for (const bool strips : {false, true}) {
      const std::string label = std::string(name) + (strips ? "/sort-first" : "/sort-last");
      benchmark::RegisterBenchmark(label.c_str(), split, std::string(name), strips)
          ->Arg(2)
          ->Arg(4)
          ->Arg(6)
          ->Unit(benchmark::kMillisecond);
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) {
    return 1;
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
