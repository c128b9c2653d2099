#pragma once
// FillShares: the share of its footprint (the pixels its bounding box
// covers, terrain::Frustum::footprint) each tile filled when it was last
// drawn (fragments that passed the depth test over the footprint's pixels
// within the window drawn), so that a balancer can price a tile's fill by
// what its drawing really shades rather than by its footprint, which counts
// the box's sides and hidden ground. A tile not yet drawn is priced at the
// mean share of those that were (its whole footprint while there are
// none). A footprint that grew or shrank since the drawing scales the fill
// at most kMaxChange times: a tile nearing the camera grows fast, and what
// it fills does not jump with it. Pure code, one thread.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <unordered_map>

namespace loadbalance {

class FillShares {
public:
  // Overdraw within one tile (its own folds) lets a share pass 1; a report
  // beyond this is not a drawing's.
  static constexpr double kMaxShare = 16;
  // Most tiles remembered: past it the table starts again.
  static constexpr std::size_t kMaxTiles = std::size_t{1} << 22;
  static constexpr double kMaxChange = 1.5;

  // Whether a drawing could pass `fragments` over `pixels` of a footprint:
  // pixels > 0 and a finite share in [0, kMaxShare].
  static bool plausible(double fragments, double pixels);
  // Tile `code` passed `fragments` over `pixels` of its footprint; false
  // (nothing recorded) when that is not plausible.
  bool record(std::uint64_t code, double fragments, double pixels);
  // The tile's fill for a footprint of `pixels` now: its share of it, the
  // change from the footprint it was measured on limited to kMaxChange,
  // and never more than the footprint now holds.
  double estimate(std::uint64_t code, double pixels) const;
  double meanShare() const { return shares_.empty() ? 1.0 : std::max(0.0, sum_ / double(shares_.size())); }
  std::size_t size() const { return shares_.size(); }

private:
  struct Measured {
    double share = 0, pixels = 0; // of the footprint it was drawn in
  };
  std::unordered_map<std::uint64_t, Measured> shares_;
  double sum_ = 0; // of the shares
};

} // namespace loadbalance
