#pragma once
// TileCache: the RAM pool of decoded tiles (the thesis's RAM pool and
// loaders, chapter 6), shared by every consumer of one store.
//
//  - A byte budget with least-recently-used eviction. The budget bounds the
//    bytes the pool holds; a tile evicted while a consumer still holds its
//    shared_ptr lives on until that consumer lets go.
//  - One copy of each tile however many consumers ask for it: a tile is
//    loaded once, and a tile being loaded is never loaded again meanwhile.
//  - Loader threads read from the store asynchronously, highest priority
//    first across all consumers.
//  - Each consumer has one request queue; request() replaces it, so requests
//    the view has moved away from are cancelled before they are read.
//  - A storage model (bandwidth, per-read latency, one device) can make the
//    store behave like an HDD or a slow network share, and reads can drop
//    their bytes from the OS page cache so cold reads stay cold.
// All methods are thread-safe. Holds a reference to the store, which must
// outlive it; owns the loader threads, joined when it is destroyed.

#include <terrain/LodSelector.h>
#include <terrain/TileStore.h>

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <vector>

namespace terrain {

// A modelled device behind the store: each loader read also waits latency +
// bytes / bandwidth, one read at a time (all 0: no model).
struct StorageModel {
  double bandwidth = 0; // bytes per second, 0: as fast as the real disk
  double latency = 0;   // seconds per read (seek + rotation)
  // The thesis's local HDD: 140 MB/s, 8 ms per read.
  static StorageModel hdd() { return {140e6, 0.008}; }
  // A share on a 1 Gbit network: 110 MB/s, 2 ms per read.
  static StorageModel network() { return {110e6, 0.002}; }
  // The run configuration's names: "hdd", "network"; anything else (the
  // configuration allows only "none") is no model.
  static StorageModel named(std::string_view name) {
    return name == "hdd" ? hdd() : name == "network" ? network() : StorageModel{};
  }
};

// The pool's budget, loaders and storage model, fixed when the pool is made.
struct CacheOptions {
  std::uint64_t budgetBytes = 512ull << 20; // decoded tiles held by the pool
  int loaderThreads = 2;                    // asynchronous readers
  StorageModel storage;                     // default: no model
  bool dropPageCache = false;               // evict read bytes from the OS page cache
  // Most tiles one device read brings: a loader reads the wanted tiles stored
  // next to the one it serves in the same read (1: a read per tile).
  int maxTilesPerRead = 64;
  // Loaders compute each whole tile's split errors (Tile::splitErrors) for
  // the renderer's adaptive meshes: about 0.7 ms and 17 KiB a 64-cell tile.
  bool splitErrors = true;
};

// The pool's figures since it was made (stats()).
struct CacheStats {
  std::vector<std::int64_t> hits;   // get() found the tile, per level
  std::vector<std::int64_t> misses; // get() did not, per level
  std::int64_t loads = 0;           // tiles read from the store
  std::int64_t evictions = 0;
  std::int64_t cancelled = 0;  // requests dropped before they were read
  std::int64_t failures = 0;   // reads that failed (see errors())
  std::uint64_t bytesRead = 0; // stored (compressed) bytes of the tiles loaded
  std::int64_t reads = 0;      // device reads: one read brings a run of tiles stored side by side
  double modelledSeconds = 0;  // device time the storage model charged
};

class TileCache {
public:
  // Starts the loader threads; throws std::runtime_error naming the store
  // when the system cannot give it threads (a process or memory limit).
  TileCache(const TileStore& store, CacheOptions options);
  ~TileCache();
  TileCache(const TileCache&) = delete;
  TileCache& operator=(const TileCache&) = delete;

  // A new consumer (a renderer, a rank's frame loop); returns its id.
  int addConsumer();
  // Replaces the consumer's wanted tiles; those no longer wanted are cancelled.
  void request(int consumer, const std::vector<FetchRequest>& wanted);
  // The tile if resident (a hit, which refreshes its LRU position), else
  // nullptr (a miss). Never blocks on the disk.
  std::shared_ptr<const Tile> get(const TileKey& key);
  // The same, counting the hit or miss for `consumer` too (its own counters:
  // consumers sharing a pool do not see each other's).
  std::shared_ptr<const Tile> get(const TileKey& key, int consumer);
  // Whether the tile is resident, without touching LRU order or statistics.
  bool resident(const TileKey& key) const;
  // The tile if resident, else nullptr, without touching LRU order or
  // statistics (a look at a neighbour's samples, not a use of the tile).
  std::shared_ptr<const Tile> peek(const TileKey& key) const;
  // Blocks until no request is pending or being read (tests, warm-up).
  void waitIdle();

  CacheStats stats() const;
  // The pool's statistics with the hits and misses of `consumer` alone.
  CacheStats stats(int consumer) const;
  std::uint64_t residentBytes() const;
  std::size_t residentTiles() const;
  const TileStore& store() const { return store_; }
  const CacheOptions& options() const { return options_; }
  // The codes (TileKey::code()) of the tiles held, unordered.
  std::vector<std::uint64_t> residentKeys() const;
  // Messages of failed reads, each naming the store and the tile.
  std::vector<std::string> errors() const;
  // A resource failure of a loader (out of memory), "" if none: the run
  // cannot go on, and the caller ends it with this message.
  std::string fatalError() const;
  static std::uint64_t tileBytes(const Tile& tile);

private:
  struct Entry {
    std::shared_ptr<const Tile> tile;
    std::list<std::uint64_t>::iterator lru;
  };
  void loaderLoop();    // serveRequests, ending the loader with fatal_ set when memory runs out
  void serveRequests(); // the loop of one loader thread
  // The entries one read brings along with `key`'s (locked): wanted tiles
  // stored right before and after it, in pack order, at most
  // maxTilesPerRead and kRunBytes, reading through at most kGapBytes of
  // unwanted ones at a time.
  std::vector<const TileEntry*> runAround(const TileKey& key) const;
  std::uint64_t oneTileBytes() const; // a decoded tile in the pool
  static constexpr std::uint64_t kRunBytes = 1u << 20;
  static constexpr std::uint64_t kGapBytes = 64u << 10;
  // Device time for one read under the storage model (serialised like one disk).
  void chargeStorage(std::uint64_t bytes);

  const TileStore& store_;
  const CacheOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable idle_;
  std::unordered_map<std::uint64_t, Entry> resident_;
  std::list<std::uint64_t> lru_; // front: most recently used
  std::uint64_t bytes_ = 0;
  std::vector<std::vector<FetchRequest>> queues_; // per consumer, by priority
  struct Counts {
    std::vector<std::int64_t> hits, misses; // per level
  };
  std::vector<Counts> counts_; // per consumer
  std::unordered_set<std::uint64_t> inFlight_;
  std::uint64_t reservedBytes_ = 0; // decoded bytes of the runs being read, not yet in the pool
  std::unordered_set<std::uint64_t> failed_;
  CacheStats stats_;
  std::vector<std::string> errors_;
  std::string fatal_;
  std::mutex device_;
  double deviceFreeAt_ = 0; // steady-clock seconds
  bool stop_ = false;
  std::vector<std::thread> loaders_;
};

// One attempt of a settle() loop: whether nothing more is wanted, whether
// the attempt itself made progress (put a mesh on the GPU, rebuilt one with
// a neighbour's samples), and, for a fixed set of wanted tiles, how much of
// it is still wanted (tiles not on the GPU, meshes waiting for a
// neighbour). kUnknown where what is wanted grows as tiles arrive (a
// render's selection refines as its parents land).
struct SettleStep {
  static constexpr std::size_t kUnknown = std::size_t(-1);
  bool done = false;
  bool progressed = false;
  std::size_t wanting = kUnknown;
};
// Rounds a settle() loop goes on while what it wants never falls below the
// least it has wanted: more than fits goes round in circles (each upload
// evicts another wanted mesh, each read another wanted tile).
inline constexpr int kSettlePatience = 8;
// What settle() did.
struct Settled {
  int rounds = 0;       // attempts that were not done (each followed by a wait for the pool)
  bool stalled = false; // stopped because nothing more could arrive
  double waitedMs = 0;  // wall time in cache.waitIdle()
};
// Repeats `step` until it is done, or until nothing more can arrive: an
// attempt that made no progress while the pool read and failed nothing new
// in the wait after it (a failed read, a tile that does not fit the GPU
// budget), or kSettlePatience attempts in a row that counted what they
// want and never wanted less than the least so far (a set larger than the
// GPU or RAM budget). At most `maxRounds` waits. The one loop behind every "until
// everything wanted is on the GPU" of the renderers (priming, complete
// renders, a flight's last view, a rank's share).
Settled settle(TileCache& cache, int maxRounds, const std::function<SettleStep()>& step);

} // namespace terrain
