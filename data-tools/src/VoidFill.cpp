#include <datatools/VoidFill.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace datatools {

namespace {

// The 8 compass rays, in the order their contributions are summed.
constexpr int kDx[8] = {1, 1, 0, -1, -1, -1, 0, 1};
constexpr int kDy[8] = {0, 1, 1, 1, 0, -1, -1, -1};
constexpr std::uint8_t kVoid = 1;   // not filled (yet)
constexpr std::uint8_t kFilled = 2; // filled in an earlier pass
constexpr int kNone = std::numeric_limits<int>::max();

// What one pass gathers for each pending sample: the weighted sum of the
// first known sample along each ray, and the sum of the weights.
struct Accumulator {
  double sum = 0, weights = 0;
};

// One ray direction's sweep. For every sample it finds the steps to the
// first known sample (valid, or filled in an earlier pass) along the ray,
// starting at the sample itself, by a recurrence over the row the ray steps
// into: rows are visited against the ray, so that row is done first. Each
// pending sample then adds the sample `limit` steps away or nearer. O(w*h)
// time, two rows of memory.
class RaySweep {
public:
  RaySweep(const float* raw, const std::uint8_t* voids, int w, int h) : raw_(raw), voids_(voids), w_(w), h_(h) {}

  void run(int d, int limit, const std::vector<std::uint32_t>& pending, std::vector<Accumulator>& acc) {
    const int dx = kDx[d], dy = kDy[d];
    const double diagonal = dx != 0 && dy != 0 ? 2.0 : 1.0;
    // The ray's own row (dy == 0) runs against dx within the row; other rays
    // read the previous row, so any order within the row does.
    std::vector<int> here(std::size_t(w_), kNone), next(std::size_t(w_), kNone);
    const int yFirst = dy > 0 ? h_ - 1 : 0, yStep = dy > 0 ? -1 : 1;
    for (int i = 0, y = yFirst; i < h_; ++i, y += yStep) {
      const std::size_t row = std::size_t(y) * std::size_t(w_);
      const bool nextRowExists = dy == 0 || (y + dy >= 0 && y + dy < h_);
      const int xFirst = dx > 0 ? w_ - 1 : 0, xStep = dx > 0 ? -1 : 1;
      for (int j = 0, x = xFirst; j < w_; ++j, x += xStep) {
        if (voids_[row + std::size_t(x)] != kVoid) {
          here[std::size_t(x)] = 0;
          continue;
        }
        const int nx = x + dx;
        int steps = kNone;
        if (nx >= 0 && nx < w_ && nextRowExists) {
          const int after = dy == 0 ? here[std::size_t(nx)] : next[std::size_t(nx)];
          steps = after == kNone ? kNone : after + 1;
        }
        here[std::size_t(x)] = steps;
      }
      // The pending samples of this row (they are sorted by index).
      const auto first = std::lower_bound(pending.begin(), pending.end(), static_cast<std::uint32_t>(row));
      for (auto p = first; p != pending.end() && *p < row + std::size_t(w_); ++p) {
        const int x = static_cast<int>(*p - row);
        const int steps = here[std::size_t(x)];
        if (steps > limit) { // kNone included
          continue;
        }
        const std::size_t k = std::size_t(y + dy * steps) * std::size_t(w_) + std::size_t(x + dx * steps);
        const double dist2 = double(steps) * steps * diagonal;
        Accumulator& a = acc[std::size_t(p - pending.begin())];
        a.sum += raw_[k] / dist2;
        a.weights += 1.0 / dist2;
      }
      std::swap(here, next);
    }
  }

private:
  const float* raw_;
  const std::uint8_t* voids_;
  int w_, h_;
};

} // namespace

VoidFillResult fillVoids(float* raw, std::uint8_t* voids, int w, int h, int radius, bool roundToInteger, int maxPasses,
                         const VoidFillProgress& progress) {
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
  std::vector<Accumulator> acc(pending.size());
  RaySweep sweep(raw, voids, w, h);
  for (int pass = 1; !pending.empty(); ++pass) {
    if (maxPasses > 0 && pass > maxPasses) {
      result.complete = false;
      result.unfilled = std::move(pending);
      return result;
    }
    if (progress) {
      progress(pass, pending.size());
    }
    // The first pass searches the radius; later ones the whole ray, so any
    // void closes within three more passes (see the header).
    const int limit = pass == 1 ? radius : kNone - 1;
    std::fill(acc.begin(), acc.end(), Accumulator{});
    for (int d = 0; d < 8; ++d) {
      sweep.run(d, limit, pending, acc);
    }
    // Commit after the pass, so a pass only reads what was known before it.
    std::size_t keep = 0;
    for (std::size_t p = 0; p < pending.size(); ++p) {
      const Accumulator& a = acc[p];
      if (a.weights > 0) {
        raw[pending[p]] = static_cast<float>(roundToInteger ? std::round(a.sum / a.weights) : a.sum / a.weights);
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
    acc.resize(keep);
  }
  return result;
}

} // namespace datatools
