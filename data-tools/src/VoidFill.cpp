#include <datatools/VoidFill.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace datatools {

namespace {

constexpr int kDx[8] = {1, 1, 0, -1, -1, -1, 0, 1};
constexpr int kDy[8] = {0, 1, 1, 1, 0, -1, -1, -1};
constexpr std::uint8_t kVoid = 1;   // not filled (yet)
constexpr std::uint8_t kFilled = 2; // filled in an earlier pass

} // namespace

VoidFillResult fillVoids(float* raw, std::uint8_t* voids, int w, int h, int radius, bool roundToInteger,
                         int maxPasses) {
  VoidFillResult result;
  const std::size_t n = std::size_t(w) * h;
  std::vector<std::uint32_t> pending;
  for (std::size_t i = 0; i < n; ++i) {
    if (voids[i] != 0) {
      voids[i] = kVoid;
      pending.push_back(static_cast<std::uint32_t>(i));
    }
  }
  if (pending.empty()) {
    return result;
  }
  if (pending.size() == n) {
    result.complete = false;
    result.unfilled = std::move(pending);
    return result;
  }
  std::vector<float> value(pending.size());
  for (int pass = 1; !pending.empty(); ++pass) {
    if (maxPasses > 0 && pass > maxPasses) {
      result.complete = false;
      result.unfilled = std::move(pending);
      return result;
    }
    for (std::size_t p = 0; p < pending.size(); ++p) {
      const int x = static_cast<int>(pending[p] % std::uint32_t(w)),
                y = static_cast<int>(pending[p] / std::uint32_t(w));
      double sum = 0, weights = 0;
      for (int d = 0; d < 8; ++d) {
        int cx = x, cy = y;
        for (int step = 1; step <= radius; ++step) {
          cx += kDx[d];
          cy += kDy[d];
          if (cx < 0 || cy < 0 || cx >= w || cy >= h) {
            break;
          }
          const std::size_t k = std::size_t(cy) * w + cx;
          if (voids[k] != kVoid) { // valid, or filled in an earlier pass
            const double dist2 = double(step) * step * (kDx[d] != 0 && kDy[d] != 0 ? 2.0 : 1.0);
            sum += raw[k] / dist2;
            weights += 1.0 / dist2;
            break;
          }
        }
      }
      value[p] = weights > 0 ? static_cast<float>(roundToInteger ? std::round(sum / weights) : sum / weights)
                             : std::numeric_limits<float>::quiet_NaN();
    }
    // Commit after the pass, so a pass only reads what was known before it.
    std::size_t keep = 0;
    for (std::size_t p = 0; p < pending.size(); ++p) {
      if (!std::isnan(value[p])) {
        raw[pending[p]] = value[p];
        voids[pending[p]] = kFilled;
        ++result.filled;
      } else {
        pending[keep++] = pending[p];
      }
    }
    if (keep == pending.size()) {
      result.complete = false; // no progress: nothing valid is reachable
      result.unfilled = std::move(pending);
      return result;
    }
    pending.resize(keep);
    value.resize(keep);
  }
  return result;
}

} // namespace datatools
