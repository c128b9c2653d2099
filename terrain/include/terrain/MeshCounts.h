#pragma once
// MeshCounts: what each tile's adaptive meshes really draw, per tolerance
// band (Rtin.h), for the selection's and the balancers' costs.
//
// The counts come from a tile's split errors, which the cache's loaders
// compute when the tile is read (the tiler does not: doc/renderer.md), so a
// rank knows them for the tiles it has loaded; in a parallel run every rank
// reports its new ones to rank 0 (ParallelRenderer), whose table then holds
// every tile any rank has drawn. A tile no one has loaded yet is costed as
// its full grid times the mean ratio, at that band, of the whole tiles of
// its level that are known (its full grid when none are, or when it is an
// edge tile, which always draws its full grid).
// One thread uses a table.

#include <terrain/Rtin.h>
#include <terrain/TileGrid.h>

#include <array>
#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

namespace terrain {

class MeshCounts {
public:
  MeshCounts() = default; // every tile whole (tests)
  explicit MeshCounts(const TileGrid& grid) : grid_(grid) {}

  // Tile `key`, whose full grid draws `full` triangles (skirt included), draws
  // `triangles` in each band. `local`: counted here, from the tile's own
  // samples; it replaces a record another rank reported, and is queued for
  // takeNew() when queueing is on. A remote record never replaces one.
  void record(const TileKey& key, std::int64_t full, const rtin::BandTriangles& triangles, bool local = true);
  // Its counts, or nullptr when it has none.
  const rtin::BandTriangles* find(const TileKey& key) const;
  // Whether its counts were made here (record(..., true)).
  bool countedHere(const TileKey& key) const;
  // What `key` draws at `tolerance` (metres of simplification allowed): its
  // count for the band of that tolerance, or the estimate above.
  std::int64_t triangles(const TileKey& key, std::int64_t full, double tolerance) const;
  std::size_t size() const { return counts_.size(); }

  // A rank's report: queue local records for takeNew() (off by default, so a
  // renderer that reports to no one keeps no queue).
  void setQueueing(bool on);
  struct Record {
    TileKey key;
    std::int64_t full = 0;
    rtin::BandTriangles triangles{};
  };
  // Up to `most` queued records, oldest first; the rest stay queued.
  std::vector<Record> takeNew(std::size_t most = SIZE_MAX);
  // Whether `triangles` can be tile `key`'s counts: every band at most the
  // one before it, band 0 at most `full`, at least the 10 of two triangles
  // with their skirt; an edge tile (not whole) its full grid in every band.
  bool plausible(const TileKey& key, std::int64_t full, const rtin::BandTriangles& triangles) const;

private:
  bool whole(const TileKey& key) const;
  struct Entry {
    rtin::BandTriangles triangles{};
    std::int64_t full = 0;
    bool local = false;
  };
  void addRatios(const TileKey& key, const Entry& e, double sign);
  std::optional<TileGrid> grid_;
  std::unordered_map<std::uint64_t, Entry> counts_;
  struct LevelRatios {
    std::array<double, rtin::kBands> sum{}; // of triangles / full, per band, over whole tiles
    int tiles = 0;
  };
  std::vector<LevelRatios> levels_;
  bool queueing_ = false;
  std::vector<Record> new_;
};

} // namespace terrain
