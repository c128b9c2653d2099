#include <parallel/Roi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

namespace parallel {

using terrain::ScreenRect;

namespace {

BlockRect clip(const BlockRect& r, int cols, int rows) {
  return {std::max(r.x0, 0), std::max(r.y0, 0), std::min(r.x1, cols), std::min(r.y1, rows)};
}

bool validMask(const BlockMask& mask) {
  if (mask.cols < 0 || mask.rows < 0) {
    return false;
  }
  const auto blocks = static_cast<unsigned long long>(mask.cols) * static_cast<unsigned long long>(mask.rows);
  return blocks == mask.occupied.size() && blocks <= static_cast<unsigned long long>(std::numeric_limits<int>::max());
}

// The intermediate largest hole of the thesis from the empty block (x, y):
// the biggest of the rectangles with (x, y) as top-left corner met while
// growing a square diagonally, then downwards with the width reduced on each
// failed test, then rightwards with the height reduced. Only rectangles
// larger than bestArea count; growth stops once it cannot beat bestArea.
void growHole(const EmptySat& sat, int x, int y, int maxW, int maxH, int& bestArea, BlockRect& best) {
  const auto empty = [&](int w, int h) { return sat.isEmpty({x, y, x + w, y + h}); };
  const auto keep = [&](int w, int h) {
    if (w * h > bestArea) {
      bestArea = w * h;
      best = {x, y, x + w, y + h};
    }
  };
  int side = 1;
  const int maxSide = std::min(maxW, maxH);
  while (side < maxSide && empty(side + 1, side + 1)) {
    ++side;
  }
  keep(side, side);
  for (int w = side, h = side; w > 0 && h < maxH && w * maxH > bestArea;) {
    if (empty(w, h + 1)) {
      ++h;
      keep(w, h);
    } else {
      --w;
    }
  }
  for (int w = side, h = side; h > 0 && w < maxW && h * maxW > bestArea;) {
    if (empty(w + 1, h)) {
      ++w;
      keep(w, h);
    } else {
      --h;
    }
  }
}

// The smallest hole that qualifies: at least minHoleBlocks blocks and at
// least minHoleShare of the viewport.
int minHoleArea(const RoiOptions& options, int viewportBlocks) {
  int area = std::max(options.minHoleBlocks, 1);
  const double share = options.minHoleShare * double(std::max(viewportBlocks, 0));
  if (share > double(area)) { // false for NaN
    area = share >= double(std::numeric_limits<int>::max()) ? std::numeric_limits<int>::max()
                                                            : static_cast<int>(std::ceil(share));
  }
  return area;
}

// A split of a region around its hole, as parts made of the cells of the 3x3
// grid the hole's edges cut the region into (hole: cell 1,1). Each part is
// {column from, column to, row from, row to} in cell indices; cells of no
// area drop out, so one table serves every hole position.
using Cells = std::array<int, 4>;
struct Variant {
  int parts = 0;
  std::array<Cells, 4> cells{};
  bool keepsHole = false; // a part still holds the hole: it reduces a center hole to a side hole
};

// Pinwheels (thesis fig. 5.6: the two unique center splits, and with cells
// dropping out the two corner splits and two of the side ones).
constexpr Variant clockwise{4, {{{0, 2, 0, 1}, {2, 3, 0, 2}, {1, 3, 2, 3}, {0, 1, 1, 3}}}};
constexpr Variant counterClockwise{4, {{{1, 3, 0, 1}, {2, 3, 1, 3}, {0, 2, 2, 3}, {0, 1, 0, 2}}}};
// Full-height side columns, or full-width top and bottom rows: the other two
// side splits (they equal a pinwheel for corner and through holes).
constexpr Variant columns{4, {{{0, 1, 0, 3}, {2, 3, 0, 3}, {1, 2, 0, 1}, {1, 2, 2, 3}}}};
constexpr Variant rows{4, {{{0, 3, 0, 1}, {0, 3, 2, 3}, {0, 1, 1, 2}, {2, 3, 1, 2}}}};
// One cut along a hole edge across the region: a center hole becomes a side hole.
constexpr Variant cutTop{2, {{{0, 3, 0, 1}, {0, 3, 1, 3}}}, true};
constexpr Variant cutBottom{2, {{{0, 3, 2, 3}, {0, 3, 0, 2}}}, true};
constexpr Variant cutLeft{2, {{{0, 1, 0, 3}, {1, 3, 0, 3}}}, true};
constexpr Variant cutRight{2, {{{2, 3, 0, 3}, {0, 2, 0, 3}}}, true};

constexpr std::array<const Variant*, 6> centerSplits{&clockwise, &counterClockwise, &cutTop,
                                                     &cutBottom, &cutLeft,          &cutRight};
constexpr std::array<const Variant*, 4> otherSplits{&clockwise, &counterClockwise, &columns, &rows};

struct Region {
  BlockRect rect; // the bounding box of its occupied blocks
  BlockRect hole; // its largest qualifying hole, or empty
};

class Splitter {
public:
  Splitter(const EmptySat& sat, int minHole) : sat_(sat), minHole_(minHole) { cache_.reserve(16); }

  // The bounding box of the occupied blocks in r; empty when there are none.
  BlockRect shrink(BlockRect r) const {
    if (occupied(r) == 0) {
      return {};
    }
    while (occupied({r.x0, r.y0, r.x0 + 1, r.y1}) == 0) {
      ++r.x0;
    }
    while (occupied({r.x1 - 1, r.y0, r.x1, r.y1}) == 0) {
      --r.x1;
    }
    while (occupied({r.x0, r.y0, r.x1, r.y0 + 1}) == 0) {
      ++r.y0;
    }
    while (occupied({r.x0, r.y1 - 1, r.x1, r.y1}) == 0) {
      --r.y1;
    }
    return r;
  }

  Region regionOf(const BlockRect& r) const {
    const BlockRect box = shrink(r);
    return {box, box.empty() ? BlockRect{} : largestHole(sat_, box, minHole_)};
  }

  // Splits `region` around its hole into at most 1 + extra regions, choosing
  // the split that leaves the most empty area removed: its hole (when the
  // split cuts it out), what shrinking the parts drops, and the holes the
  // parts hold, to be cut out next. False when no split fits in `extra`.
  bool split(const Region& region, int extra, std::vector<Region>& parts) {
    const BlockRect& r = region.rect;
    const BlockRect& h = region.hole;
    const std::array<int, 4> xs{r.x0, h.x0, h.x1, r.x1};
    const std::array<int, 4> ys{r.y0, h.y0, h.y1, r.y1};
    const bool center = h.x0 > r.x0 && h.x1 < r.x1 && h.y0 > r.y0 && h.y1 < r.y1;
    const auto evaluate = [&](const Variant& variant, std::vector<Region>* out) {
      long long score = variant.keepsHole ? 0 : h.area();
      int count = 0;
      for (int i = 0; i < variant.parts; ++i) {
        const Cells& c = variant.cells[std::size_t(i)];
        const BlockRect part{xs[std::size_t(c[0])], ys[std::size_t(c[2])], xs[std::size_t(c[1])],
                             ys[std::size_t(c[3])]};
        if (part.empty()) {
          continue;
        }
        const Region& sub = cached(part);
        if (sub.rect.empty()) {
          score += part.area();
          continue;
        }
        ++count;
        score += part.area() - sub.rect.area() + sub.hole.area();
        if (out != nullptr) {
          out->push_back(sub);
        }
      }
      return std::pair{score, count};
    };
    cache_.clear();
    const Variant* best = nullptr;
    long long bestScore = -1;
    int bestCount = 0;
    const auto consider = [&](const auto& variants) {
      for (const Variant* variant : variants) {
        auto [score, count] = evaluate(*variant, nullptr);
        // A cut pays off only with the side split of its hole part to follow.
        count += variant->keepsHole ? 2 : 0;
        if (count - 1 <= extra && (score > bestScore || (score == bestScore && count < bestCount))) {
          best = variant;
          bestScore = score;
          bestCount = count;
        }
      }
    };
    if (center) {
      consider(centerSplits);
    } else {
      consider(otherSplits);
    }
    if (best == nullptr) {
      return false;
    }
    evaluate(*best, &parts);
    return true;
  }

private:
  int occupied(const BlockRect& r) const { return r.area() - sat_.empties(r); }

  // Subregions recur across the variants of one split (at most 16 distinct).
  const Region& cached(const BlockRect& part) {
    for (const auto& [rect, sub] : cache_) {
      if (rect == part) {
        return sub;
      }
    }
    cache_.emplace_back(part, regionOf(part));
    return cache_.back().second;
  }

  const EmptySat& sat_;
  int minHole_;
  std::vector<std::pair<BlockRect, Region>> cache_;
};

} // namespace

EmptySat::EmptySat(const BlockMask& mask) {
  if (validMask(mask)) {
    cols_ = mask.cols;
    rows_ = mask.rows;
  }
  const std::size_t stride = std::size_t(cols_) + 1;
  sums_.assign(stride * (std::size_t(rows_) + 1), 0);
  for (std::size_t row = 0; row < std::size_t(rows_); ++row) {
    int inRow = 0;
    for (std::size_t col = 0; col < std::size_t(cols_); ++col) {
      inRow += mask.occupied[row * std::size_t(cols_) + col] == 0 ? 1 : 0;
      sums_[(row + 1) * stride + col + 1] = sums_[row * stride + col + 1] + inRow;
    }
  }
  runs_.assign(std::size_t(cols_) * std::size_t(rows_), Runs{});
  for (int row = rows_ - 1; row >= 0; --row) {
    for (int col = cols_ - 1; col >= 0; --col) {
      if (mask.occupied[index(col, row)] == 0) {
        Runs& runs = runs_[index(col, row)];
        runs.right = col + 1 < cols_ ? runs_[index(col + 1, row)].right + 1 : 1;
        runs.down = row + 1 < rows_ ? runs_[index(col, row + 1)].down + 1 : 1;
      }
    }
  }
}

int EmptySat::empties(const BlockRect& r) const {
  const BlockRect c = clip(r, cols_, rows_);
  if (c.empty()) {
    return 0;
  }
  const std::size_t stride = std::size_t(cols_) + 1;
  const auto at = [&](int x, int y) { return sums_[std::size_t(y) * stride + std::size_t(x)]; };
  return at(c.x1, c.y1) - at(c.x0, c.y1) - at(c.x1, c.y0) + at(c.x0, c.y0);
}

BlockRect largestHole(const EmptySat& sat, const BlockRect& within, int minBlocks) {
  const BlockRect w = clip(within, sat.cols(), sat.rows());
  BlockRect best;
  if (w.empty()) {
    return best;
  }
  // Scan-line order; a block's holes fit in the rectangle from it to the
  // bottom-right corner, which shrinks along a row and down the rows: stop
  // as soon as that bound cannot beat the best hole (or the minimum).
  int bestArea = std::max(minBlocks, 1) - 1;
  // Holes from a block are also no wider and no taller than its empty runs.
  for (int y = w.y0; y < w.y1 && (w.x1 - w.x0) * (w.y1 - y) > bestArea; ++y) {
    for (int x = w.x0; x < w.x1 && (w.x1 - x) * (w.y1 - y) > bestArea; ++x) {
      const int maxW = std::min(sat.emptyRight(x, y), w.x1 - x);
      const int maxH = std::min(sat.emptyDown(x, y), w.y1 - y);
      if (maxW * maxH > bestArea) {
        growHole(sat, x, y, maxW, maxH, bestArea, best);
      }
    }
  }
  return best;
}

std::vector<BlockRect> splitRegions(const BlockMask& mask, const RoiOptions& options, int viewportBlocks) {
  if (!validMask(mask)) { // unknown occupancy: read everything
    return mask.cols > 0 && mask.rows > 0 ? std::vector<BlockRect>{{0, 0, mask.cols, mask.rows}}
                                          : std::vector<BlockRect>{};
  }
  const EmptySat sat(mask);
  Splitter splitter(sat, minHoleArea(options, viewportBlocks));
  const Region whole = splitter.regionOf({0, 0, mask.cols, mask.rows});
  if (whole.rect.empty()) {
    return {};
  }
  const int maxRegions = std::max(options.maxRegions, 1);
  std::vector<BlockRect> done;
  std::vector<Region> open; // regions with a qualifying hole
  std::vector<Region> parts{whole};
  const auto file = [&] {
    for (const Region& part : parts) {
      if (part.hole.empty()) {
        done.push_back(part.rect);
      } else {
        open.push_back(part);
      }
    }
  };
  file();
  while (!open.empty()) {
    // The biggest hole first, so that a region budget goes where it pays most.
    const auto next = std::max_element(open.begin(), open.end(),
                                       [](const Region& a, const Region& b) { return a.hole.area() < b.hole.area(); });
    const Region region = *next;
    open.erase(next);
    const int extra = maxRegions - int(done.size() + open.size()) - 1;
    parts.clear();
    if (!splitter.split(region, extra, parts)) {
      done.push_back(region.rect);
      continue;
    }
    file();
  }
  std::sort(done.begin(), done.end(),
            [](const BlockRect& a, const BlockRect& b) { return a.y0 != b.y0 ? a.y0 < b.y0 : a.x0 < b.x0; });
  return done;
}

std::vector<ScreenRect> toPixels(const std::vector<BlockRect>& regions, const ScreenRect& window) {
  std::vector<ScreenRect> pixels;
  pixels.reserve(regions.size());
  for (const BlockRect& r : regions) {
    const auto edge = [](int origin, int block, int limit) {
      const long long p = static_cast<long long>(origin) + static_cast<long long>(block) * roiBlock;
      return static_cast<int>(std::clamp<long long>(p, std::numeric_limits<int>::min(), limit));
    };
    const ScreenRect p{std::max(edge(window.x0, r.x0, window.x1), window.x0),
                       std::max(edge(window.y0, r.y0, window.y1), window.y0), edge(window.x0, r.x1, window.x1),
                       edge(window.y0, r.y1, window.y1)};
    if (!p.empty()) {
      pixels.push_back(p);
    }
  }
  return pixels;
}

bool RoiBackoff::detect() {
  if (skip_ > 0) {
    --skip_;
    return false;
  }
  return true;
}

void RoiBackoff::report(bool failed) {
  constexpr int maxSkip = 64;
  if (!failed) {
    failures_ = 0;
    skip_ = 0;
    return;
  }
  failures_ = std::min(failures_ + 1, 7); // 2^7 - 1 > maxSkip: no further growth
  skip_ = std::min((1 << failures_) - 1, maxSkip);
}

RoiBackoff& RoiTracker::backoffFor(const ScreenRect& window) {
  ++uses_;
  Entry* match = nullptr;
  long long matchOverlap = 0;
  for (Entry& entry : entries_) {
    const long long area = terrain::intersect(entry.window, window).area();
    if (3 * area > 2 * entry.window.area() && area > matchOverlap) {
      match = &entry;
      matchOverlap = area;
    }
  }
  if (match == nullptr) {
    if (entries_.size() < maxEntries) {
      match = &entries_.emplace_back();
    } else {
      match = &*std::min_element(entries_.begin(), entries_.end(),
                                 [](const Entry& a, const Entry& b) { return a.lastUse < b.lastUse; });
      *match = Entry{};
    }
  }
  match->window = window;
  match->lastUse = uses_;
  return match->backoff;
}

RegionsOfInterest regionsOfInterest(std::vector<std::uint8_t> occupied, const terrain::ScreenRect& window,
                                    int viewportWidth, int viewportHeight, const RoiOptions& options) {
  const auto blocks = [](int pixels) { return (pixels + roiBlock - 1) / roiBlock; };
  BlockMask mask;
  mask.cols = blocks(window.x1 - window.x0);
  mask.rows = blocks(window.y1 - window.y0);
  mask.occupied = std::move(occupied);
  RegionsOfInterest roi;
  roi.rects = toPixels(splitRegions(mask, options, blocks(viewportWidth) * blocks(viewportHeight)), window);
  for (const terrain::ScreenRect& r : roi.rects) {
    roi.pixels += r.area();
  }
  return roi;
}

} // namespace parallel
