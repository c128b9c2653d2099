#pragma once
// FrameOptions: what the parallel frame needs of a run, typed: every
// strategy is the id its module's registry owns (Mode, CompositorId,
// CodecId, loadbalance::BalancerId and FillMeasure, Benchmark), parsed from
// the run configuration's names once, at the edge (app::frameOptions), so
// that the frame loop never compares a name. Plain data with the run
// configuration's defaults.

#include <parallel/CodecId.h>
#include <parallel/Compositor.h>
#include <parallel/LinkModel.h>
#include <parallel/Mode.h>

#include <loadbalance/Balancer.h>

#include <terrain/Result.h>
#include <terrain/TileCache.h>

#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace parallel {

// What a run measures (RunConfig::benchmark).
enum class Benchmark : std::uint8_t {
  none,         // the whole frame
  noRender,     // no drawing: read back, send, composite
  transmitOnly, // only the transfers of frame-sized regions
};
terrain::Result<Benchmark> parseBenchmark(std::string_view name);

struct FrameOptions {
  Mode mode = Mode::Single;
  int groups = 1;   // hybrid: the groups of ranks (HybridLayout); else 1
  int width = 1280; // the viewport the compositors plan for
  int height = 1024;
  std::optional<CompositorId> compositor;       // sort-last; empty: auto (the link model's, then measured per frame)
  std::optional<CodecId> codec = CodecId::none; // empty: auto (measured per frame)
  bool lossy = false;                           // auto may pick the lossy codecs
  bool roi = false;                             // region-of-interest read-back (the first frames' toggle)
  bool rankColours = false;                     // tiles tinted by their rank (the first frames' toggle)
  bool recordSet = false;                       // rank 0's statistics hold each frame's set (BalanceStats::setTiles)
  loadbalance::BalancerId balancer = loadbalance::BalancerId::staticSplit;
  double fillWeight = loadbalance::BalancerOptions::kAutoFill;
  bool measuredCosts = true;
  loadbalance::FillMeasure fill = loadbalance::FillMeasure::footprint;
  int tileParts = 16;           // sort-last units per tile
  std::vector<double> slowdown; // per rank; missing ranks 1
  Benchmark benchmark = Benchmark::none;
  bool complete = false;     // settle every share before its timed frame
  bool waitForTiles = false; // settle inside the timed frame
  std::uint64_t ramBudget = 512ull << 20;
  terrain::StorageModel storage; // the model the ranks fetch through (balancers' fetch costs)
  LinkModel link;                // the virtual cluster's network
};

} // namespace parallel
