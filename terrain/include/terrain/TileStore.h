#pragma once
// TileStore: the reader of a tile store directory (see StoreFormat.h).
//
// open() reads and checks the manifest and the index; read() fetches one
// tile with a single positioned read, decodes it and checks its checksum.
// Every failure is an error value that names the store and the tile; a
// damaged store never crashes the reader. After open() the object is
// immutable: read() may be called from any number of threads at once.

#include <terrain/Result.h>
#include <terrain/StoreFormat.h>
#include <terrain/TileGrid.h>

#include <memory>
#include <string>
#include <vector>

namespace terrain {

// One decoded tile: its raw samples, and the split errors the pool's loaders may add.
struct Tile {
  TileKey key;
  int size = 0;   // samples per side, T+1
  int validX = 0; // samples per axis whose cells hold data; the rest is padding
  int validY = 0;
  std::vector<float> raw; // size*size raw samples, row-major from the north-west
  // Adaptive meshes (Rtin.h): the split error at each sample, metres; set by
  // the tile cache's loaders for whole tiles, null otherwise.
  std::shared_ptr<const std::vector<float>> splitErrors;
  float rawAt(int col, int row) const { return raw[std::size_t(row) * size + col]; }
  // The raw surface at (col, row) samples from the tile's north-west sample,
  // fractional, cells split NW-SE as drawn (clamped to the valid samples).
  double rawSurfaceAt(double col, double row) const;
};

class TileStore {
public:
  static Result<TileStore> open(const std::string& directory);

  TileStore(TileStore&&) noexcept;
  TileStore& operator=(TileStore&&) noexcept;
  ~TileStore();

  const std::string& path() const;
  const Manifest& manifest() const;
  const TileGrid& grid() const;
  // All entries, in pack order.
  const std::vector<TileEntry>& entries() const;
  // The entry of `key`, or nullptr when the store has no such tile.
  const TileEntry* find(const TileKey& key) const;
  std::uint64_t packBytes() const;

  // How a read treats the OS page cache.
  enum class Cache {
    Keep, // normal buffered read
    Drop, // evict the bytes from the page cache afterwards, so the next read is cold
  };
  // Reads, decodes and checks one tile.
  Result<Tile> read(const TileKey& key, Cache cache = Cache::Keep) const;
  // The full-resolution surface's height in metres at leaf sample (col,
  // row), fractional (cells split NW-SE, as drawn); reads one leaf tile.
  Result<double> heightAt(double col, double row) const;
  // Reads the tiles of entries given in pack order with a single positioned
  // read of the span from the first one's start to the last one's end (the
  // bytes of tiles between them are read and skipped), then decodes and
  // checks each: one seek for a run of Z-ordered neighbours. A damaged tile
  // fails alone; when the span cannot be read, each tile is read on its own.
  std::vector<Result<Tile>> readRun(const std::vector<const TileEntry*>& run, Cache cache = Cache::Keep) const;
  // The stored (compressed) bytes of one entry, checked against the pack size.
  Result<std::vector<std::uint8_t>> readPayload(const TileEntry& entry, Cache cache = Cache::Keep) const;
  // The position of an entry in entries() (pack order).
  std::size_t indexOf(const TileEntry& entry) const { return std::size_t(&entry - entries().data()); }

  double toMetres(float raw) const { return raw * manifest().heightScale + manifest().heightOffset; }

private:
  Result<Tile> decode(const TileEntry& e, const std::uint8_t* payload, std::size_t size) const;
  struct State;
  explicit TileStore(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

// The last few tiles a single-threaded reader read, decoded, for walks that
// come back to their neighbours (the viewer's ground probe, the mesh
// export's neighbour tiles): get() reads a tile once while it stays among
// the `capacity` most recently asked for. Not thread-safe; the store must
// outlive it.
class RecentTiles {
public:
  RecentTiles(const TileStore& store, std::size_t capacity) : store_(store), capacity_(capacity) {}
  Result<std::shared_ptr<const Tile>> get(const TileKey& key);
  std::size_t reads() const { return reads_; } // tiles read from the store so far

private:
  const TileStore& store_;
  std::size_t capacity_;
  std::size_t reads_ = 0;
  std::vector<std::shared_ptr<const Tile>> recent_; // most recent first
};

} // namespace terrain
