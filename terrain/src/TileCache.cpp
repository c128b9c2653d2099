#include <terrain/TileCache.h>

#include <algorithm>
#include <chrono>

namespace terrain {

namespace {

double nowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

} // namespace

std::uint64_t TileCache::tileBytes(const Tile& tile) { return tile.raw.size() * sizeof(float) + sizeof(Tile); }

TileCache::TileCache(const TileStore& store, CacheOptions options) : store_(store), options_(options) {
  stats_.hits.assign(store.grid().levels, 0);
  stats_.misses.assign(store.grid().levels, 0);
  for (int i = 0; i < std::max(1, options_.loaderThreads); ++i) {
    loaders_.emplace_back([this] { loaderLoop(); });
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

std::shared_ptr<const Tile> TileCache::get(const TileKey& key) {
  std::lock_guard lock(mutex_);
  const auto it = resident_.find(key.code());
  if (it == resident_.end()) {
    if (key.level >= 0 && key.level < static_cast<int>(stats_.misses.size())) {
      ++stats_.misses[key.level];
    }
    return nullptr;
  }
  lru_.splice(lru_.begin(), lru_, it->second.lru);
  ++stats_.hits[key.level];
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

std::uint64_t TileCache::residentBytes() const {
  std::lock_guard lock(mutex_);
  return bytes_;
}

std::size_t TileCache::residentTiles() const {
  std::lock_guard lock(mutex_);
  return resident_.size();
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

void TileCache::loaderLoop() {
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
    const std::uint64_t c = key.code();
    inFlight_.insert(c);
    lock.unlock();

    const TileEntry* entry = store_.find(key);
    chargeStorage(entry != nullptr ? entry->storedBytes : 0);
    auto tile = store_.read(key, options_.dropPageCache ? TileStore::Cache::Drop : TileStore::Cache::Keep);

    lock.lock();
    inFlight_.erase(c);
    // Served: the request is done, whether or not the tile stays resident (a
    // consumer that still wants an evicted tile asks again; no thrashing).
    for (auto& q : queues_) {
      q.erase(std::remove_if(q.begin(), q.end(), [&](const FetchRequest& f) { return f.key.code() == c; }), q.end());
    }
    if (!tile) {
      failed_.insert(c);
      ++stats_.failures;
      errors_.push_back(tile.error());
    } else {
      ++stats_.loads;
      stats_.bytesRead += entry != nullptr ? entry->storedBytes : 0;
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
    idle_.notify_all();
  }
}

} // namespace terrain
