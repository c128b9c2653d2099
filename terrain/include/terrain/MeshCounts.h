#pragma once
// MeshCounts: what each tile's adaptive meshes really draw, per tolerance
// band (Rtin.h), for the selection's and the balancers' costs.
//
// The counts come from a tile's split errors, which the cache's loaders
// compute when the tile is read (the tiler does not: doc/renderer.md), so a
// rank knows them for the tiles it has loaded; in a parallel run every rank
// reports its new ones to rank 0 (ParallelRenderer), whose table then holds
// every tile any rank has drawn. A tile no one has loaded yet is costed as
// its full grid times the mean ratio, at that band, of the tiles of its
// level that are known (its full grid when none are).
// One thread uses a table.

#include <terrain/Rtin.h>
#include <terrain/TileGrid.h>

#include <array>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace terrain {

class MeshCounts {
public:
  // Tile `key`, whose full grid draws `full` triangles (skirt included), draws
  // `triangles` in each band. A key recorded again keeps its first record
  // (a tile's counts do not change).
  void record(const TileKey& key, std::int64_t full, const rtin::BandTriangles& triangles);
  // Its counts, or nullptr when it has none.
  const rtin::BandTriangles* find(const TileKey& key) const;
  // What `key` draws at `tolerance` (metres of simplification allowed): its
  // count for the band of that tolerance, or the estimate above.
  std::int64_t triangles(const TileKey& key, std::int64_t full, double tolerance) const;
  std::size_t size() const { return counts_.size(); }

  // The records made since the last call, oldest first (a rank's report).
  struct Record {
    TileKey key;
    std::int64_t full = 0;
    rtin::BandTriangles triangles{};
  };
  std::vector<Record> takeNew();
  // Whether `triangles` can be a tile's counts: every band at most the one
  // before it, band 0 at most `full`, and at least the 18 of two triangles
  // with their skirt (checks a report).
  static bool plausible(std::int64_t full, const rtin::BandTriangles& triangles);

private:
  std::unordered_map<std::uint64_t, rtin::BandTriangles> counts_;
  struct LevelRatios {
    std::array<double, rtin::kBands> sum{}; // of triangles / full, per band
    int tiles = 0;
  };
  std::vector<LevelRatios> levels_;
  std::vector<Record> new_;
};

} // namespace terrain
