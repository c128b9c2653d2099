#pragma once
// CostCorrection: what drawing really costs against what the cost model
// (triangles plus fill) says, measured from the ranks' draw times. A rank
// reports only its total, so its ratio of measured to predicted time
// (relative to the frame's: the ranks' mean in logs weighted by their
// predicted costs, so a frame slower as a whole teaches nothing and the
// factors do not drift as a whole) is what its whole part learns:
//  - sort-last: every tile of the range. As ranges move, a tile is measured
//    among other neighbours, and what belongs to the tile separates from
//    what belonged to its range. A tile not measured yet takes its nearest
//    measured ancestor's factor (up to 4 levels up), else 1.
//  - sort-first: every column of the strip (a tile spans strips, a column
//    does not); a tile's factor is the mean over its columns. What the
//    model misses lies on the screen (overdraw in one part of the view), as
//    Equalizer's load equalizer assumes of the whole load; here only the
//    model's error is carried from frame to frame, not the load.
// A factor moves part way per frame (damping) and stays within
// [1/kMaxFactor, kMaxFactor]. What the model cannot see (overdraw, the
// GL's own costs) is so measured, while the split still follows this
// frame's set. Pure code, one thread.

#include <loadbalance/Balancer.h>

#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace loadbalance {

class CostCorrection {
public:
  // Most a cost can be corrected either way.
  static constexpr double kMaxFactor = 16;
  // Most a rank's ratio to the frame's counts either way in one frame.
  static constexpr double kMaxRatio = 4;
  // Most tiles remembered: past it the table starts again.
  static constexpr std::size_t kMaxTiles = std::size_t{1} << 22;

  // `damping`: the share of its last factor a tile or column keeps per
  // frame (0: follow the last frame alone, 1: never learn).
  explicit CostCorrection(double damping = 0.5);

  // `frame` with each tile's triangles and pixels scaled by its factor.
  Frame corrected(const Frame& frame) const;

  // What a split gave each rank: per rank, the tiles its part met (their
  // keys) and what each cost there in the split's units (> 0), and so the
  // part's predicted cost.
  struct Part {
    std::vector<std::uint64_t> keys;
    std::vector<double> costs;
    double predicted = 0;
  };
  // The split of `frame` (its corrected costs) into `bounds` and its parts
  // (partsOf), kept until the reports of that frame arrive; `rates`: each
  // rank's speed in ms per unit of cost, as the balancer priced it (empty:
  // 1 for every rank).
  void remember(const Frame& frame, const std::vector<int>& bounds, std::vector<Part> parts,
                std::vector<double> rates = {});
  // Each remembered part's predicted cost, per rank (empty: none remembered).
  std::vector<double> predicted() const;
  // The reports of the frame last remembered: each rank's draw time against
  // its part's prediction times its rate. A rank with non-finite, negative
  // or no figures teaches nothing, nor do fewer than two usable ranks or
  // reports of another rank count; ratios are taken in logs, so no finite
  // figure overflows. What was remembered is used once.
  void learn(const std::vector<RankReport>& reports);
  // A sort-last tile's factor: its own, else its nearest measured
  // ancestor's, else 1.
  double tileFactor(std::uint64_t key) const;
  // A sort-first column's factor (1 beyond those measured).
  double columnFactor(int column) const;
  std::size_t tilesMeasured() const { return tiles_.size(); }

private:
  double tileLog(std::uint64_t key) const;
  double damping_;
  std::unordered_map<std::uint64_t, double> tiles_; // sort-last: log of each measured tile's factor
  std::vector<double> columns_;                     // sort-first: log of each column's factor
  struct Pending {
    bool columns = false;
    int length = 0;
    std::vector<int> bounds;
    std::vector<Part> parts;
    std::vector<double> rates;
  } pending_;
};

// The cost of each tile in each part of `bounds` under DrawCost's rule
// (sort-last: the range's share of the tile's units of its triangles plus
// its fill, all of them for a whole tile; sort-first: every strip a
// tile meets pays `wholeShare` of its triangles whole and its columns' part
// of the rest and of its fill): per part, the tiles it meets and their costs.
std::vector<CostCorrection::Part> partsOf(const Frame& frame, const std::vector<int>& bounds, double wholeShare,
                                          double fillWeight);

} // namespace loadbalance
