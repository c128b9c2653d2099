#pragma once
// Balancer: where to split the next frame's work between N ranks (thesis
// ch. 4.7). Pure code: no MPI, no GL, no store; rank 0 of a run owns one
// balancer and calls it from one thread, once per frame.
//
// Both decompositions are one problem on an axis of whole units:
//  - sort-first: the axis is the viewport's columns (0 .. width); a tile
//    covers the columns of its screen rectangle, and every rank whose strip
//    meets them draws it (its triangles spread evenly over them, so each
//    strip pays its part; a fetch is paid whole by every rank that needs it);
//  - sort-last: the axis is the rendering set in its Z order, a run of
//    units per tile (frameOf's `parts`: 1, whole tiles, as the thesis's
//    ranges); a range that ends inside a tile draws its part of the tile's
//    triangles, and pays that share of the tile's cost (its fetch whole).
// A balancer returns N + 1 bounds rising from 0 to the axis length, every
// part at least `minShare` of an equal share wide (when the axis has room
// for it), so no rank is ever left without work.
//
// Strategies, one file each, picked by name (makeBalancer):
//   static       equal parts: what the run did before balancing
//   time-based   Equalizer's load equalizer: last frame's per-rank times, damped
//   lod-aware    equal cost in the current frame's rendering set: each tile's
//                triangles (what its mesh draws) plus its fill (fillWeight),
//                corrected by what its tiles (sort-last) or columns
//                (sort-first) measured when last drawn (measuredCosts)
//   cache-aware  per rank: draw cost at its measured speed, plus the fetch
//                cost of each tile it does not hold

#include <terrain/Result.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace loadbalance {

// One tile of the frame's rendering set, in the set's Z order.
struct Tile {
  std::uint64_t key = 0;  // the tile's key (terrain::TileKey::code())
  double triangles = 0;   // what drawing it costs
  int begin = 0, end = 0; // the units it covers: [begin, end) (sort-last: i * parts, (i + 1) * parts)
  double bytes = 0;       // stored bytes: what fetching it reads
  double pixels = 0;      // its footprint within the viewport (terrain::footprintWithin): what filling it may cost
};

// What one rank measured in the last frame.
struct RankReport {
  double renderMs = 0;    // every stage its share drives: select .. read-back, fetch waits included
  double fetchMs = 0;     // of which waiting for tiles to arrive
  double drawMs = 0;      // of which the GL's: upload .. read-back (a software GL rasterises as late as the read-back)
  double triangles = 0;   // drawn
  double pixels = 0;      // of its tiles' footprints within its window (Tile::pixels), summed
  double bytesLoaded = 0; // read from the store
  double tilesLoaded = 0; // read from the store (with fetchMs: what a fetch cost this rank)
  double capacityTiles = 0; // tiles its RAM pool holds (0: unlimited); a part of more is fetched again each frame
  double slowdown = 1;      // the emulated factor the run gave this rank (1: none); not read by balancers
  std::vector<std::uint64_t> resident; // keys of the tiles it holds (GPU or RAM), sorted; only cache-aware reads them
};

// The store as a rank sees it: what fetching costs.
struct FetchModel {
  double latencyMs = 0.1;    // per device read
  double bytesPerMs = 500e3; // device bandwidth
  double tilesPerRead = 8;   // tiles one read brings on average (runs of Z-order neighbours)
  double ms(double bytes) const { return latencyMs / tilesPerRead + bytes / bytesPerMs; }
  // What fetching one tile of `bytes` costs a rank that measured
  // `msPerTile` (0: not measured): the measurement, else the model.
  double ms(double bytes, double msPerTile) const { return msPerTile > 0 ? msPerTile : ms(bytes); }
};

// What a balancer splits: the frame's axis, its rendering set on it, and the last
// frame's bounds and reports.
struct Frame {
  int length = 0;                // axis units: columns (sort-first) or tiles' parts (sort-last)
  bool columns = false;          // the units are screen columns (sort-first), not the set's tiles
  std::vector<Tile> tiles;       // the rendering set
  std::vector<int> bounds;       // the last frame's N + 1 bounds in this frame's units (empty: none yet)
  std::vector<RankReport> ranks; // the last frame's reports, one per rank (empty: none yet)
  FetchModel fetch;
};

// The strategies' settings, copied into a balancer when it is made (makeBalancer).
struct BalancerOptions {
  double damping =
      0.5; // time-based, cache-aware's speed estimates, measured costs: 0 follows the last frame, 1 never moves
  double minShare = 0.1; // every part at least this fraction of an equal share
                         // lod-aware, cache-aware in sort-first: the share of a triangle's cost a
                         // strip pays whole for every tile it meets (vertices, set-up), the rest
                         // spread over the tile's columns (fill). On llvmpipe at 1280x1024 with
                         // measured costs 0-0.25 balance best, 1 worst (doc/balancing.md).
  double wholeShare = 0.25;
  // lod-aware, cache-aware: what filling a tile costs, in triangles per
  // pixel of its footprint (Tile::pixels); 0: triangles alone, the
  // thesis's LOD-aware cost; kAutoFill: measured on the run from the ranks'
  // reports (FillFit.h), `fillFallback` until the reports determine it.
  // RunConfig's fill_weight defaults to it (doc/balancing.md).
  static constexpr double kAutoFill = -1;
  double fillWeight = kAutoFill;
  double fillFallback = 0.1;
  // lod-aware, cache-aware: each tile's cost corrected by what drawing it
  // measured (CostCorrection.h): the ranks' draw times against their parts'
  // predictions, carried by the tiles from frame to frame. false: the model
  // alone (the thesis's frame-only LOD-aware cost).
  bool measuredCosts = true;
  // cache-aware: where moving would fetch more, last frame's bounds stay
  // while its model puts their slowest rank within this fraction of the best
  // split's (the rates it measures are that noisy: doc/balancing.md).
  double hysteresis = 0.05;
};

class Balancer {
public:
  virtual ~Balancer() = default;
  virtual std::string_view name() const = 0;
  // N + 1 bounds for `ranks` parts of `frame`'s axis (ranks >= 1).
  virtual std::vector<int> split(const Frame& frame, int ranks) = 0;
  // The fill weight the last split used (0 for the strategies that do not cost tiles).
  virtual double fillWeight() const { return 0.0; }
  // Whether split() reads the tiles each rank holds (RankReport::resident):
  // only then do the ranks gather and send them.
  virtual bool needsResidency() const { return false; }
};

// The strategies, as the run configuration names them once (parseBalancer)
// and the frame loop holds them from then on.
enum class BalancerId : std::uint8_t { staticSplit, timeBased, lodAware, cacheAware };
// Every strategy's name, in the order above.
std::span<const std::string_view> balancerNames();
std::string_view balancerName(BalancerId id);
// An unknown name is an error listing the valid ones.
terrain::Result<BalancerId> parseBalancer(std::string_view name);
// Whether the strategy prices tiles (lod-aware, cache-aware): only those
// read fill_weight, fill and measured_costs.
bool costsTiles(BalancerId id);
std::unique_ptr<Balancer> makeBalancer(BalancerId id, BalancerOptions options = {});
// The strategy called `name`; an unknown name is an error listing the valid ones.
terrain::Result<std::unique_ptr<Balancer>> makeBalancer(std::string_view name, BalancerOptions options = {});

// What a tile's fill is measured by (RunConfig's fill).
enum class FillMeasure : std::uint8_t {
  footprint, // the pixels its bounding box covers on screen
  fragments, // those times the share its last drawing filled (an occlusion query per tile)
};
std::span<const std::string_view> fillNames();
terrain::Result<FillMeasure> parseFill(std::string_view name);

// Helpers the strategies share (Splits.cpp).
// Equal parts of [0, length].
std::vector<int> equalBounds(int length, int ranks);
// Bounds that cut `cumulative` (length + 1 non-decreasing values: the cost
// of units [0, u)) into parts of equal cost, rounded to the nearest unit.
std::vector<int> equalCostBounds(const std::vector<double>& cumulative, int ranks);
// The cost of each unit of the axis when each tile's `cost` is spread
// evenly over the units it covers; returned as the running sum (length + 1).
std::vector<double> cumulativeCost(const Frame& frame, const std::function<double(const Tile&)>& cost);
// The same of the tiles' triangles.
std::vector<double> cumulativeTriangles(const Frame& frame);
// The narrowest part: minShare of an equal share, floored, at least 1 unit
// (0 when the axis has fewer units than ranks).
int minimumUnits(int length, int ranks, double minShare);
// `bounds` made valid: 0 first, length last, non-decreasing, every part at
// least minimumUnits wide.
std::vector<int> withMinimumShare(std::vector<int> bounds, int length, double minShare);
// The triangles part [a, b) draws of `t`: a strip (`columns`) every tile it
// meets whole, a range its share of each tile's units.
double drawnOf(const Tile& t, int a, int b, bool columns);
// Several ranks' reports as one part's (hybrid's groups, which share a strip):
// its times those of its slowest rank (the group finishes with it), its work
// summed, its residency the union, its capacity the sum (0 when any rank's is
// unlimited), its slowdown the mean.
RankReport combined(std::span<const RankReport> reports);
// Largest over the mean of `values` (1 when all are 0): the imbalance of per-rank times.
double imbalance(const std::vector<double>& values);

} // namespace loadbalance
