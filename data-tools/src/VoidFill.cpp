#include <datatools/VoidFill.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace datatools {

namespace {

constexpr int kDx[8] = {1, 1, 0, -1, -1, -1, 0, 1};
constexpr int kDy[8] = {0, 1, 1, 1, 0, -1, -1, -1};

} // namespace

VoidFillResult fillVoids(float* raw, const std::uint8_t* voids, int w, int h, int radius, bool roundToInteger) {
  VoidFillResult result;
  const std::size_t n = std::size_t(w) * h;
  if (std::find(voids, voids + n, std::uint8_t{1}) == voids + n) {
    return result; // nothing to fill: the common case, kept cheap
  }
  // known[i]: usable as a source in the current pass.
  std::vector<std::uint8_t> known(n);
  std::vector<std::size_t> pending;
  for (std::size_t i = 0; i < n; ++i) {
    known[i] = voids[i] == 0 ? 1 : 0;
    if (voids[i] != 0) {
      pending.push_back(i);
    }
  }
  if (pending.empty()) {
    return result;
  }
  if (pending.size() == n) {
    result.complete = false;
    return result;
  }
  std::vector<float> value(pending.size());
  std::vector<std::uint8_t> found(pending.size());
  while (!pending.empty()) {
    for (std::size_t p = 0; p < pending.size(); ++p) {
      const int x = static_cast<int>(pending[p] % w), y = static_cast<int>(pending[p] / w);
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
          if (known[k] != 0) {
            const double dist2 = double(step) * step * (kDx[d] != 0 && kDy[d] != 0 ? 2.0 : 1.0);
            sum += raw[k] / dist2;
            weights += 1.0 / dist2;
            break;
          }
        }
      }
      found[p] = weights > 0 ? 1 : 0;
      if (weights > 0) {
        const double v = sum / weights;
        value[p] = static_cast<float>(roundToInteger ? std::round(v) : v);
      }
    }
    // Commit after the pass, so a pass only reads what was known before it.
    std::size_t keep = 0;
    for (std::size_t p = 0; p < pending.size(); ++p) {
      if (found[p] != 0) {
        raw[pending[p]] = value[p];
        known[pending[p]] = 1;
        ++result.filled;
      } else {
        pending[keep] = pending[p];
        value[keep] = value[p];
        ++keep;
      }
    }
    if (keep == pending.size()) {
      result.complete = false; // no progress: nothing valid is reachable
      return result;
    }
    pending.resize(keep);
    value.resize(keep);
    found.resize(keep);
  }
  return result;
}

} // namespace datatools
