#include <parallel/Decomposition.h>

#include <algorithm>
#include <string>

namespace parallel {

using terrain::fail;
using terrain::ScreenRect;

std::vector<ScreenRect> verticalStrips(int width, int height, int n) {
  std::vector<ScreenRect> strips;
  if (n <= 0) {
    return strips;
  }
  width = std::max(width, 0);
  height = std::max(height, 0);
  strips.reserve(std::size_t(n));
  for (int i = 0; i < n; ++i) {
    strips.push_back({int((long long)i * width / n), 0, int((long long)(i + 1) * width / n), height});
  }
  return strips;
}

terrain::Result<std::vector<ScreenRect>> verticalStrips(int width, int height, const std::vector<int>& splits) {
  int previous = 0;
  for (const int x : splits) {
    if (x < previous || x > width) {
      return fail("sort-first splits must be non-decreasing in [0, " + std::to_string(width) + "], got " +
                  std::to_string(x) + " after " + std::to_string(previous));
    }
    previous = x;
  }
  if (width < 0 || height < 0) {
    return fail("sort-first viewport " + std::to_string(width) + "x" + std::to_string(height));
  }
  std::vector<ScreenRect> strips;
  strips.reserve(splits.size() + 1);
  int x0 = 0;
  for (const int x : splits) {
    strips.push_back({x0, 0, x, height});
    x0 = x;
  }
  strips.push_back({x0, 0, width, height});
  return strips;
}

std::vector<DataRange> equalRanges(int n) {
  std::vector<DataRange> ranges;
  ranges.reserve(std::size_t(std::max(n, 0)));
  for (int i = 0; i < n; ++i) {
    ranges.push_back({double(i) / n, i + 1 == n ? 1.0 : double(i + 1) / n});
  }
  return ranges;
}

terrain::Result<std::vector<int>> assignToRanges(const std::vector<std::int64_t>& costs,
                                                 const std::vector<DataRange>& ranges) {
  if (ranges.empty() || ranges.front().begin != 0.0 || ranges.back().end != 1.0) {
    return fail("data ranges must partition [0, 1]: the first must begin at 0 and the last end at 1");
  }
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    if (!(ranges[i].begin <= ranges[i].end) || (i + 1 < ranges.size() && ranges[i].end != ranges[i + 1].begin)) {
      return fail("data range " + std::to_string(i) + " [" + std::to_string(ranges[i].begin) + ", " +
                  std::to_string(ranges[i].end) + ") does not end where the next begins");
    }
  }
  double total = 0;
  for (std::size_t i = 0; i < costs.size(); ++i) {
    if (costs[i] < 0) {
      return fail("item " + std::to_string(i) + " has a negative cost " + std::to_string(costs[i]));
    }
    total += double(costs[i]);
  }
  // The last non-empty range also holds 1 (trailing items of zero cost).
  std::size_t last = ranges.size() - 1;
  while (ranges[last].begin == ranges[last].end) {
    --last; // stops: the ranges span [0, 1]
  }
  std::vector<int> owner(costs.size());
  std::size_t range = 0;
  double before = 0;
  for (std::size_t i = 0; i < costs.size(); ++i) {
    // Midpoints grow with i, so one pass over the ranges suffices.
    const double mid = total > 0 ? (before + 0.5 * double(costs[i])) / total : (double(i) + 0.5) / double(costs.size());
    before += double(costs[i]);
    while (range < last && mid >= ranges[range].end) {
      ++range;
    }
    owner[i] = int(range);
  }
  return owner;
}

} // namespace parallel
