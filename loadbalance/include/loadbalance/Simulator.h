#pragma once
// Simulator: a cluster of ranks on synthetic frames, to test the balancers
// without MPI or GL. Each rank draws its part at its own speed (as the
// renderer does: a tile across a strip bound is drawn by both strips, a
// tile across a range bound in parts) and fetches
// the tiles its cache (LRU, a tile budget) lacks under the storage model;
// its report feeds the balancer's next split, as ParallelRenderer's do.
// Not thread-safe; deterministic.

#include <loadbalance/Balancer.h>

#include <cstdint>
#include <functional>
#include <list>
#include <unordered_map>
#include <vector>

namespace loadbalance {

// The cluster a Simulator models: each rank's speed, what drawing and fetching cost,
// and each rank's cache.
struct SimulatedCluster {
  std::vector<double> slowdown; // per rank: 1 nominal, 2 draws twice as slowly; its size is the rank count
  double msPerTriangle = 1e-4;  // a nominal rank's drawing
  double fixedMs = 1;           // per frame whatever the part (clear, read-back)
  FetchModel fetch;             // what a tile its cache lacks costs
  std::size_t cacheTiles = 0;   // tiles a rank's cache holds (LRU); 0: every tile it ever drew
  // What drawing a tile really costs over what its triangles say (the
  // overdraw or GL costs no model sees); empty: 1. Reports still give the
  // triangles the set says.
  std::function<double(const Tile&)> costFactor;
};

// One frame's outcome.
struct SimulatedStep {
  std::vector<int> bounds;         // what the balancer chose
  std::vector<double> renderMs;    // per rank
  std::vector<double> bytesLoaded; // per rank
  double frameMs = 0;              // the slowest rank
  double imbalance = 1;            // slowest over mean
};

class Simulator {
public:
  explicit Simulator(SimulatedCluster cluster);
  int ranks() const { return int(cluster_.slowdown.size()); }
  // Splits `tiles` (units [0, length): screen columns if `columns`, else
  // the set's tiles, each over its run of parts) with `balancer`, given the
  // last step's bounds (rescaled to this length) and reports, and runs the
  // frame: a strip draws every tile it meets whole, a range its part of each.
  SimulatedStep step(Balancer& balancer, std::vector<Tile> tiles, int length, bool columns = false);

private:
  SimulatedCluster cluster_;
  std::vector<int> bounds_;
  int length_ = 0;
  std::vector<RankReport> reports_;
  struct Cache {
    std::list<std::uint64_t> order; // most recent first
    std::unordered_map<std::uint64_t, std::list<std::uint64_t>::iterator> where;
  };
  std::vector<Cache> caches_;
};

// A sort-last rendering set of `count` tiles in Z order: keys first + i,
// triangles uneven along the set (a few dense clusters, as near fields are),
// `bytes` each.
std::vector<Tile> syntheticSet(std::uint64_t first, int count, std::uint32_t seed, double bytes = 40e3);
// A sort-first set over `width` columns: tiles whose rectangles cover a few
// to a few hundred columns, denser towards the horizon's middle.
std::vector<Tile> syntheticStrips(std::uint64_t first, int count, int width, std::uint32_t seed, double bytes = 40e3);

} // namespace loadbalance
