#include <terrain/TileCache.h>

#include <terrain/Rtin.h>

#include <algorithm>
#include <chrono>
#include <new>
#include <stdexcept>
#include <system_error>
#include <unordered_set>

namespace terrain {

namespace {

double nowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

} // namespace

std::uint64_t TileCache::tileBytes(const Tile& tile) {
  return (tile.raw.size() + (tile.splitErrors ? tile.splitErrors->size() : 0)) * sizeof(float) + sizeof(Tile);
}

TileCache::TileCache(const TileStore& store, CacheOptions options) : store_(store), options_(options) {
  stats_.hits.assign(store.grid().levels, 0);
  stats_.misses.assign(store.grid().levels, 0);
  try {
    for (int i = 0; i < std::max(1, options_.loaderThreads); ++i) {
      loaders_.emplace_back([this] { loaderLoop(); });
    }
  } catch (const std::system_error& e) {
    // No thread for a loader (a process or memory limit): stop the ones that
    // started, so none is left running, and say what failed.
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& t : loaders_) {
      t.join();
    }
    throw std::runtime_error("cannot start the tile loader threads of " + store.path() + " (" + e.what() + ")");
  }
}

TileCache::~TileCache() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (auto& t : loaders_) {
    t.join();
  }
}

int TileCache::addConsumer() {
  std::lock_guard lock(mutex_);
  queues_.emplace_back();
  counts_.push_back(
      {std::vector<std::int64_t>(stats_.hits.size(), 0), std::vector<std::int64_t>(stats_.hits.size(), 0)});
  return static_cast<int>(queues_.size()) - 1;
}

void TileCache::request(int consumer, const std::vector<FetchRequest>& wanted) {
  {
    std::lock_guard lock(mutex_);
    auto& queue = queues_.at(consumer);
    std::unordered_set<std::uint64_t> keep;
    for (const auto& r : wanted) {
      keep.insert(r.key.code());
    }
    for (const auto& old : queue) {
      const std::uint64_t c = old.key.code();
      if (keep.count(c) == 0 && resident_.count(c) == 0 && inFlight_.count(c) == 0) {
        ++stats_.cancelled;
      }
    }
    queue = wanted;
    std::stable_sort(queue.begin(), queue.end(),
                     [](const FetchRequest& a, const FetchRequest& b) { return a.priority > b.priority; });
  }
  wake_.notify_all();
}

std::shared_ptr<const Tile> TileCache::get(const TileKey& key) { return get(key, -1); }

std::shared_ptr<const Tile> TileCache::get(const TileKey& key, int consumer) {
  std::lock_guard lock(mutex_);
  Counts* mine =
      consumer >= 0 && consumer < static_cast<int>(counts_.size()) ? &counts_[std::size_t(consumer)] : nullptr;
  const bool counted = key.level >= 0 && key.level < static_cast<int>(stats_.misses.size());
  const auto it = resident_.find(key.code());
  if (it == resident_.end()) {
    if (counted) {
      ++stats_.misses[key.level];
      if (mine != nullptr) {
        ++mine->misses[key.level];
      }
    }
    return nullptr;
  }
  lru_.splice(lru_.begin(), lru_, it->second.lru);
  ++stats_.hits[key.level];
  if (mine != nullptr) {
    ++mine->hits[key.level];
  }
  return it->second.tile;
}

bool TileCache::resident(const TileKey& key) const {
  std::lock_guard lock(mutex_);
  return resident_.count(key.code()) != 0;
}

std::shared_ptr<const Tile> TileCache::peek(const TileKey& key) const {
  std::lock_guard lock(mutex_);
  const auto it = resident_.find(key.code());
  return it == resident_.end() ? nullptr : it->second.tile;
}

void TileCache::waitIdle() {
  std::unique_lock lock(mutex_);
  idle_.wait(lock, [&] {
    if (!fatal_.empty()) {
      return true; // a loader has ended: what it was reading will not arrive
    }
    if (!inFlight_.empty()) {
      return false;
    }
    for (const auto& q : queues_) {
      for (const auto& r : q) {
        const std::uint64_t c = r.key.code();
        if (resident_.count(c) == 0 && failed_.count(c) == 0 && store_.grid().contains(r.key)) {
          return false;
        }
      }
    }
    return true;
  });
}

CacheStats TileCache::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

CacheStats TileCache::stats(int consumer) const {
  std::lock_guard lock(mutex_);
  CacheStats s = stats_;
  const Counts& mine = counts_.at(std::size_t(consumer));
  s.hits = mine.hits;
  s.misses = mine.misses;
  return s;
}

std::uint64_t TileCache::residentBytes() const {
  std::lock_guard lock(mutex_);
  return bytes_;
}

std::size_t TileCache::residentTiles() const {
  std::lock_guard lock(mutex_);
  return resident_.size();
}

std::vector<std::uint64_t> TileCache::residentKeys() const {
  std::lock_guard lock(mutex_);
  std::vector<std::uint64_t> keys;
  keys.reserve(resident_.size());
  for (const auto& [code, entry] : resident_) {
    keys.push_back(code);
  }
  return keys;
}

std::string TileCache::fatalError() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return fatal_;
}

std::vector<std::string> TileCache::errors() const {
  std::lock_guard lock(mutex_);
  return errors_;
}

void TileCache::chargeStorage(std::uint64_t bytes) {
  const StorageModel& m = options_.storage;
  if (m.bandwidth <= 0 && m.latency <= 0) {
    return;
  }
  const double cost = m.latency + (m.bandwidth > 0 ? double(bytes) / m.bandwidth : 0.0);
  double end = 0;
  {
    // One device: reads queue behind each other, as on one spindle.
    std::lock_guard lock(device_);
    const double start = std::max(nowSeconds(), deviceFreeAt_);
    deviceFreeAt_ = start + cost;
    end = deviceFreeAt_;
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(std::max(0.0, end - nowSeconds())));
  std::lock_guard lock(mutex_);
  stats_.modelledSeconds += cost;
}

std::uint64_t TileCache::oneTileBytes() const {
  const auto side = std::uint64_t(store_.grid().tileSize) + 1;
  return side * side * sizeof(float) * (options_.splitErrors ? 2 : 1) + sizeof(Tile);
}

std::vector<const TileEntry*> TileCache::runAround(const TileKey& key) const {
  const TileEntry* seed = store_.find(key);
  if (seed == nullptr) {
    return {};
  }
  // What some consumer wants and nobody has or is reading.
  std::unordered_set<std::uint64_t> wanted;
  for (const auto& q : queues_) {
    for (const FetchRequest& f : q) {
      const std::uint64_t c = f.key.code();
      if (resident_.count(c) == 0 && inFlight_.count(c) == 0 && failed_.count(c) == 0) {
        wanted.insert(c);
      }
    }
  }
  const std::vector<TileEntry>& all = store_.entries();
  const std::size_t at = store_.indexOf(*seed);
  std::size_t lo = at, hi = at; // the run: wanted entries within [lo, hi]
  std::uint64_t span = seed->storedBytes;
  // Companions only fill the pool's headroom: they must not evict what is
  // resident, nor the tile asked for (inserted last).
  const std::uint64_t oneTile = oneTileBytes();
  const std::uint64_t taken = bytes_ + reservedBytes_ + oneTile; // other loaders' runs count too
  const std::uint64_t headroom = options_.budgetBytes > taken ? options_.budgetBytes - taken : 0;
  const std::size_t most =
      std::min<std::size_t>(std::size_t(std::max(options_.maxTilesPerRead, 1)), 1 + headroom / oneTile);
  // Extends the run by wanted tiles stored next to it; the bytes of a few
  // unwanted tiles between them are read through (cheaper than a seek).
  auto grow = [&](bool forward) {
    std::size_t edge = forward ? hi : lo;
    std::uint64_t gap = 0;
    while ((forward ? edge + 1 < all.size() : edge > 0) && hi - lo + 1 < most) {
      const std::size_t next = forward ? edge + 1 : edge - 1;
      const TileEntry& first = all[std::min(edge, next)];
      const TileEntry& second = all[std::max(edge, next)];
      if (second.offset != first.offset + first.storedBytes || span + gap + all[next].storedBytes > kRunBytes) {
        return; // not back to back, or the read would grow too long
      }
      edge = next;
      if (wanted.count(all[next].key.code()) == 0) {
        gap += all[next].storedBytes;
        if (gap > kGapBytes) {
          return;
        }
        continue;
      }
      span += gap + all[next].storedBytes;
      gap = 0;
      (forward ? hi : lo) = next;
    }
  };
  grow(true);
  grow(false);
  std::vector<const TileEntry*> run;
  for (std::size_t i = lo; i <= hi; ++i) {
    if (i == at || wanted.count(all[i].key.code()) != 0) {
      run.push_back(&all[i]);
    }
  }
  return run;
}

void TileCache::loaderLoop() {
  try {
    serveRequests();
  } catch (const std::bad_alloc&) {
    // Out of memory anywhere in a loader: the loader ends, the cache says
    // why (fatalError), and nobody waits for what it was reading.
    std::lock_guard lock(mutex_);
    if (fatal_.empty()) {
      fatal_ = "out of memory in a tile loader of " + store_.path() + " (RAM pool budget " +
               std::to_string(options_.budgetBytes >> 20) + " MiB)";
    }
    idle_.notify_all();
  }
}

void TileCache::serveRequests() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    // The most urgent request of any consumer that nobody has served yet.
    const FetchRequest* best = nullptr;
    for (const auto& q : queues_) {
      // Queues are sorted: the first request still to serve is the queue's best.
      const auto r = std::find_if(q.begin(), q.end(), [&](const FetchRequest& f) {
        const std::uint64_t c = f.key.code();
        return resident_.count(c) == 0 && inFlight_.count(c) == 0 && failed_.count(c) == 0 &&
               store_.grid().contains(f.key);
      });
      if (r != q.end() && (best == nullptr || r->priority > best->priority)) {
        best = &*r;
      }
    }
    if (best == nullptr) {
      if (inFlight_.empty()) {
        idle_.notify_all();
      }
      wake_.wait(lock);
      continue;
    }
    const TileKey key = best->key;
    const std::vector<const TileEntry*> run = runAround(key);
    std::uint64_t spanBytes = 0;
    if (!run.empty()) {
      spanBytes = run.back()->offset + run.back()->storedBytes - run.front()->offset;
    }
    for (const TileEntry* e : run) {
      inFlight_.insert(e->key.code());
    }
    inFlight_.insert(key.code());
    const std::uint64_t reserved = std::max<std::size_t>(run.size(), 1) * oneTileBytes();
    reservedBytes_ += reserved;
    lock.unlock();

    chargeStorage(spanBytes);
    const TileStore::Cache cache = options_.dropPageCache ? TileStore::Cache::Drop : TileStore::Cache::Keep;
    std::vector<Result<Tile>> tiles;
    std::string outOfMemory;
    try {
      if (run.empty()) {
        tiles.push_back(store_.read(key, cache)); // no such entry: read() names the problem
      } else {
        tiles = store_.readRun(run, cache);
      }
      for (Result<Tile>& tile : tiles) {
        if (options_.splitErrors && tile && rtin::fits(tile->size, tile->validX, tile->validY)) {
          tile->splitErrors = std::make_shared<const std::vector<float>>(
              rtin::splitErrors(tile->raw.data(), tile->size, store_.manifest().heightScale));
        }
      }
    } catch (const std::bad_alloc&) {
      // A resource failure, not a damaged tile: every tile of the read fails,
      // and the cache reports it as fatal so the caller ends the run.
      outOfMemory = "out of memory reading tile " + key.str() + " (RAM pool budget " +
                    std::to_string(options_.budgetBytes >> 20) + " MiB)";
      tiles.clear();
      for (std::size_t i = 0; i < std::max<std::size_t>(run.size(), 1); ++i) {
        tiles.emplace_back(fail(outOfMemory));
      }
    }

    lock.lock();
    if (!outOfMemory.empty() && fatal_.empty()) {
      fatal_ = outOfMemory;
    }
    reservedBytes_ -= reserved;
    ++stats_.reads;
    // The tile asked for goes in last, so its companions never evict it.
    std::vector<std::size_t> order(tiles.size());
    for (std::size_t i = 0; i < order.size(); ++i) {
      order[i] = i;
    }
    std::stable_partition(order.begin(), order.end(),
                          [&](std::size_t i) { return !run.empty() && !(run[i]->key == key); });
    for (const std::size_t i : order) {
      const std::uint64_t c = (run.empty() ? key : run[i]->key).code();
      inFlight_.erase(c);
      // Served: the request is done, whether or not the tile stays resident (a
      // consumer that still wants an evicted tile asks again; no thrashing).
      for (auto& q : queues_) {
        q.erase(std::remove_if(q.begin(), q.end(), [&](const FetchRequest& f) { return f.key.code() == c; }), q.end());
      }
      Result<Tile>& tile = tiles[i];
      if (!tile) {
        failed_.insert(c);
        ++stats_.failures;
        errors_.push_back(tile.error());
        continue;
      }
      ++stats_.loads;
      stats_.bytesRead += run.empty() ? 0 : run[i]->storedBytes;
      auto shared = std::make_shared<const Tile>(std::move(*tile));
      bytes_ += tileBytes(*shared);
      lru_.push_front(c);
      resident_[c] = Entry{std::move(shared), lru_.begin()};
      while (bytes_ > options_.budgetBytes && !lru_.empty()) {
        const std::uint64_t victim = lru_.back();
        lru_.pop_back();
        const auto it = resident_.find(victim);
        bytes_ -= tileBytes(*it->second.tile);
        resident_.erase(it);
        ++stats_.evictions;
      }
    }
    inFlight_.erase(key.code());
    idle_.notify_all();
  }
}

Settled settle(TileCache& cache, int maxRounds, const std::function<SettleStep()>& step) {
  Settled settled;
  std::size_t fewest = SettleStep::kUnknown;
  int sinceFewer = 0;
  for (int i = 0; i < maxRounds; ++i) {
    const CacheStats before = cache.stats();
    const SettleStep s = step();
    if (s.done) {
      break;
    }
    if (s.wanting != SettleStep::kUnknown) {
      if (fewest == SettleStep::kUnknown || s.wanting < fewest) {
        fewest = s.wanting;
        sinceFewer = 0;
      } else if (++sinceFewer >= kSettlePatience) {
        settled.stalled = true; // round in circles: what is wanted does not fit
        break;
      }
    }
    ++settled.rounds;
    const auto t = std::chrono::steady_clock::now();
    cache.waitIdle();
    settled.waitedMs += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
    const CacheStats after = cache.stats();
    if (!s.progressed && after.loads == before.loads && after.failures == before.failures) {
      settled.stalled = true;
      break;
    }
  }
  return settled;
}

} // namespace terrain
