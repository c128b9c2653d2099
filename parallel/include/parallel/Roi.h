#pragma once
// Region of interest (thesis ch. 5.2): which parts of a rank's window hold
// drawn pixels, as a few rectangles, so that only they are read back, sent
// and composited.
//
// The GL side computes a block mask (TerrainRenderer::occupancy): one flag
// per 16x16-pixel block of the window, set when some pixel of the block has
// depth > 0. Here, on the CPU: a summed-area table over the mask's empty
// blocks answers "is this rectangle empty" in four lookups; the largest empty
// rectangle (a hole) is searched by the thesis's three-fold growth from every
// empty block (diagonally, then upwards with shrinking width, then sideways
// with shrinking height); a region is split around its largest hole in the
// way that leaves the most hole area to remove in its parts, recursively,
// until no hole is large enough or the region count is reached.
//
// Pure code: no GL, no MPI.

#include <terrain/Camera.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace parallel {

inline constexpr int roiBlock = 16; // pixels per block side

// Flags over a window, row 0 the top row of blocks; the last column and row
// may be partial blocks (window sizes need not be multiples of 16).
struct BlockMask {
  int cols = 0;
  int rows = 0;
  std::vector<std::uint8_t> occupied; // cols * rows, row-major, 1 = some pixel drawn
  bool at(int col, int row) const { return occupied[std::size_t(row) * std::size_t(cols) + std::size_t(col)] != 0; }
};

// Rectangles in block units: [x0, x1) x [y0, y1), y down.
struct BlockRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int area() const { return empty() ? 0 : (x1 - x0) * (y1 - y0); }
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  bool operator==(const BlockRect&) const = default;
};

// How far splitRegions cuts a mask, and when a detection counts as failed (the caller's
// test, for RoiBackoff).
struct RoiOptions {
  int minHoleBlocks = 200;     // a hole is cut out only when it has at least this many blocks
  double minHoleShare = 0.002; // ... and at least this share of the viewport's blocks
  int maxRegions = 16;         // at most this many rectangles (below 1: 1)
  double failShare = 0.8;      // ROIs covering at least this share of the window: detection failed
};

// Summed-area table of empty blocks: empties(r) counts the empty blocks in r
// (the part of r inside the mask). A mask whose flags do not number
// cols * rows gives a table of no blocks. Immutable once built, so any
// thread may query it.
class EmptySat {
public:
  explicit EmptySat(const BlockMask& mask);
  int empties(const BlockRect& r) const;
  bool isEmpty(const BlockRect& r) const { return empties(r) == r.area(); }
  int cols() const { return cols_; }
  int rows() const { return rows_; }
  // Empty blocks in a row from (col, row) rightwards and downwards, that
  // block included (0 when it is occupied); (col, row) must lie in the
  // table. Bounds for the hole search.
  int emptyRight(int col, int row) const { return runs_[index(col, row)].right; }
  int emptyDown(int col, int row) const { return runs_[index(col, row)].down; }

private:
  struct Runs {
    int right = 0;
    int down = 0;
  };
  std::size_t index(int col, int row) const { return std::size_t(row) * std::size_t(cols_) + std::size_t(col); }

  int cols_ = 0, rows_ = 0;
  std::vector<int> sums_;  // (cols + 1) * (rows + 1)
  std::vector<Runs> runs_; // cols * rows
};

// A largest empty rectangle inside `within` by the thesis's search (which
// is exact: from each empty block its three growth phases reach the largest
// hole with that block as a corner); an empty rect when it is smaller than
// minBlocks.
// Mirrored to our y axis: blocks are scanned from the top row down and each
// hole grows towards the bottom-right corner of `within`.
BlockRect largestHole(const EmptySat& sat, const BlockRect& within, int minBlocks);

// The ROI rectangles of a mask: disjoint, inside the mask, each the bounding
// box of occupied blocks it holds, together covering every occupied block.
// No occupied block: no rectangles; a mask whose flags do not number
// cols * rows: the whole mask. viewportBlocks: the block count of the full
// viewport, for minHoleShare. At most options.maxRegions rectangles, in
// scan-line order of their top-left corners.
std::vector<BlockRect> splitRegions(const BlockMask& mask, const RoiOptions& options, int viewportBlocks);

// Block rectangles as pixel rectangles of a window whose top-left pixel is
// (window.x0, window.y0), clipped to the window.
std::vector<terrain::ScreenRect> toPixels(const std::vector<BlockRect>& regions, const terrain::ScreenRect& window);

// The whole detection on the CPU: the ROI of `window` (of a viewport of
// viewportWidth x viewportHeight pixels) from its block flags as
// TerrainRenderer::occupancy gives them, as pixel rectangles, and the
// pixels they cover.
struct RegionsOfInterest {
  std::vector<terrain::ScreenRect> rects;
  long long pixels = 0;
};
RegionsOfInterest regionsOfInterest(std::vector<std::uint8_t> occupied, const terrain::ScreenRect& window,
                                    int viewportWidth, int viewportHeight, const RoiOptions& options = {});

// When to run detection (thesis ch. 5.2): always, until a detection fails
// (its ROIs cover >= failShare of the window); then the next 1 frame reads
// the whole window; after a second consecutive failure 3 frames, then 7,
// 15, 31, 63, and 64 from then on. A success resets the schedule.
// Not thread-safe: one owner's thread.
class RoiBackoff {
public:
  // Whether this frame runs detection (advances the schedule).
  bool detect();
  // The outcome of this frame's detection.
  void report(bool failed);
  int skipping() const { return skip_; } // frames still to skip

private:
  int failures_ = 0;
  int skip_ = 0;
};

// One backoff per requested area, kept across frames (thesis: a new area
// inherits the statistics of an old one it overlaps by more than 2/3 of the
// old one's area; else it starts fresh), for windows that move with load
// balancing.
// Holds at most maxEntries areas; when full, the one asked for least recently
// gives its place to a new one. Not thread-safe: one tracker per thread.
class RoiTracker {
public:
  static constexpr std::size_t maxEntries = 64;

  RoiTracker() { entries_.reserve(maxEntries); }
  // The backoff of the stored area that `window` overlaps by more than 2/3
  // of the stored area (the most overlapped one; it takes `window` as its
  // area), else of a new area. The reference stays valid while the tracker
  // lives; its entry may go to another area after maxEntries newer ones.
  RoiBackoff& backoffFor(const terrain::ScreenRect& window);
  std::size_t size() const { return entries_.size(); }

private:
  struct Entry {
    terrain::ScreenRect window;
    RoiBackoff backoff;
    std::uint64_t lastUse = 0;
  };
  std::vector<Entry> entries_;
  std::uint64_t uses_ = 0;
};

} // namespace parallel
