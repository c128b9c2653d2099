#include <loadbalance/FillShares.h>

#include <algorithm>
#include <cmath>

namespace loadbalance {

bool FillShares::plausible(double fragments, double pixels) {
  const double share = fragments / pixels;
  return pixels > 0 && std::isfinite(share) && share >= 0 && share <= kMaxShare;
}

bool FillShares::record(std::uint64_t code, double fragments, double pixels) {
  if (!plausible(fragments, pixels)) {
    return false;
  }
  const double share = fragments / pixels;
  if (shares_.size() >= kMaxTiles && !shares_.contains(code)) {
    shares_.clear();
    sum_ = 0;
  }
  auto [it, added] = shares_.try_emplace(code, Measured{share, pixels});
  sum_ += added ? share : share - it->second.share;
  it->second = {share, pixels};
  return true;
}

double FillShares::estimate(std::uint64_t code, double pixels) const {
  const auto it = shares_.find(code);
  if (it == shares_.end()) {
    return pixels * meanShare();
  }
  const Measured& m = it->second;
  // Never more than its footprint now could hold (at its own overdraw).
  return std::min(m.share * std::clamp(pixels, m.pixels / kMaxChange, m.pixels * kMaxChange),
                  pixels * std::max(1.0, m.share));
}

} // namespace loadbalance
