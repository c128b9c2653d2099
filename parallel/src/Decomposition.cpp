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

std::vector<int> HybridLayout::members(int g) const {
  std::vector<int> out;
  out.reserve(std::size_t(size()));
  for (int r = leader(g); r < leader(g) + size(); ++r) {
    out.push_back(r);
  }
  return out;
}

std::vector<int> HybridLayout::leaders() const {
  std::vector<int> out;
  out.reserve(std::size_t(groups));
  for (int g = 0; g < groups; ++g) {
    out.push_back(leader(g));
  }
  return out;
}

terrain::Result<HybridLayout> hybridLayout(int ranks, int groups) {
  if (ranks < 1 || groups < 1 || groups > ranks || ranks % groups != 0) {
    return fail("hybrid: " + std::to_string(groups) + " groups of " + std::to_string(ranks) +
                " ranks (expected a number of groups from 1 to " + std::to_string(std::max(ranks, 1)) +
                " that divides the rank count, so that every group has as many ranks)");
  }
  return HybridLayout{ranks, groups};
}

} // namespace parallel
