#pragma once
// TileGrid: the quadtree geometry of a tile store, shared by the tiler and the
// renderer. Pure arithmetic, no I/O.
//
// Level 0 is the single root tile; level `levels-1` is the leaf level at the
// source resolution. A tile holds (T+1)x(T+1) samples; neighbouring tiles share
// their border samples. At level l the sample spacing is step(l) = 2^(levels-1-l)
// leaf samples: sample i of level l sits on leaf sample i*step(l). Samples whose
// leaf position lies beyond the data (i*step > width-1) replicate the nearest
// edge sample ("padding"); every cell that intersects the data is covered, so a
// level's surface spans the data region exactly once. Renderers clip at the
// data bounds.

#include <algorithm>
#include <cstdint>
#include <string>

namespace terrain {

// A tile's place in the quadtree: its level, and its column and row of tiles at that level.
struct TileKey {
  int level = 0;
  int x = 0; // column of tiles, west to east
  int y = 0; // row of tiles, north to south

  friend bool operator==(const TileKey&, const TileKey&) = default;
  std::string str() const;
  // A 64-bit key for hash maps: level in the top byte, then x and y (28 bits each).
  std::uint64_t code() const {
    return (std::uint64_t(level) << 56) | (std::uint64_t(std::uint32_t(x) & 0xfffffffu) << 28) |
           std::uint64_t(std::uint32_t(y) & 0xfffffffu);
  }
  // The key of a code; fromCode(k.code()) == k for every key with x, y in [0, 2^28).
  static TileKey fromCode(std::uint64_t code) {
    return TileKey{int(code >> 56), int((code >> 28) & 0xfffffffu), int(code & 0xfffffffu)};
  }
  // Child q in 0..3 (bit 0: east half, bit 1: south half) at the level below.
  TileKey child(int q) const { return TileKey{level + 1, 2 * x + (q & 1), 2 * y + (q >> 1)}; }
};

// Interleaves the bits of x and y (x in the even bits): the Z-order curve.
std::uint64_t mortonCode(std::uint32_t x, std::uint32_t y);

struct TileGrid {
  int tileSize = 256; // T: cells per tile side, a power of two
  int levels = 1;     // number of levels, root included
  int width = 0;      // leaf samples west-east (>= 2)
  int height = 0;     // leaf samples north-south (>= 2)

  // The fewest levels whose root tile covers width x height samples.
  static int levelsFor(int width, int height, int tileSize);

  int leafLevel() const { return levels - 1; }
  // Leaf samples between two neighbouring samples of `level`.
  std::int64_t step(int level) const { return std::int64_t{1} << (levels - 1 - level); }
  // Samples of `level` needed to cover the data, per axis.
  std::int64_t samplesX(int level) const { return ceilDiv(width - 1, step(level)) + 1; }
  std::int64_t samplesY(int level) const { return ceilDiv(height - 1, step(level)) + 1; }
  // Tiles of `level` that hold data, per axis.
  int tilesX(int level) const { return static_cast<int>(ceilDiv(samplesX(level) - 1, tileSize)); }
  int tilesY(int level) const { return static_cast<int>(ceilDiv(samplesY(level) - 1, tileSize)); }
  bool contains(const TileKey& k) const {
    return k.level >= 0 && k.level < levels && k.x >= 0 && k.y >= 0 && k.x < tilesX(k.level) && k.y < tilesY(k.level);
  }
  // Samples of tile `k` (per axis, <= T+1) whose cells intersect the data;
  // the rest of the (T+1)^2 samples are padding.
  int validX(const TileKey& k) const {
    return static_cast<int>(std::min<std::int64_t>(tileSize, samplesX(k.level) - 1 - std::int64_t{k.x} * tileSize)) + 1;
  }
  int validY(const TileKey& k) const {
    return static_cast<int>(std::min<std::int64_t>(tileSize, samplesY(k.level) - 1 - std::int64_t{k.y} * tileSize)) + 1;
  }
  // Leaf sample position of the tile's north-west sample.
  std::int64_t leafX(const TileKey& k) const { return std::int64_t{k.x} * tileSize * step(k.level); }
  std::int64_t leafY(const TileKey& k) const { return std::int64_t{k.y} * tileSize * step(k.level); }
  // Total number of tiles that hold data, all levels.
  std::int64_t tileCount() const;

  static std::int64_t ceilDiv(std::int64_t a, std::int64_t b) { return (a + b - 1) / b; }
};

} // namespace terrain
