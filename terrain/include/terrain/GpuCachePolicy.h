#pragma once
// GpuCachePolicy: what a rank's GPU holds, and what to evict, GL-free.
//
// The renderer owns the GL objects; this class owns the bookkeeping: one
// entry per tile mesh (its bytes and the frame that last drew it) within a
// byte budget, least recently drawn evicted first, never a tile drawn in the
// frame being prepared, never a pinned tile (the coarse levels primed before
// the first frame, so every frame has a resident ancestor). Bytes outside any tile (shared index buffers) are
// charged with `chargeShared`. The load balancer asks it what a rank holds.
// Not thread-safe: one renderer (one GL context's thread) uses it.

#include <terrain/TileGrid.h>

#include <cstdint>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <vector>

namespace terrain {

class GpuCachePolicy {
public:
  explicit GpuCachePolicy(std::uint64_t budgetBytes) : budget_(budgetBytes) {}

  std::uint64_t budget() const { return budget_; }
  void setBudget(std::uint64_t bytes) { budget_ = bytes; }
  std::uint64_t bytes() const { return bytes_; }
  bool holds(const TileKey& key) const { return tiles_.count(key.code()) != 0; }
  std::size_t tiles() const { return tiles_.size(); }
  // Every tile held (unordered).
  std::vector<TileKey> held() const;

  // The tile is drawn in `frame` (no effect if not held).
  void touch(const TileKey& key, std::uint64_t frame);
  // Which tiles to evict, least recently drawn first, so that `more` bytes
  // fit the budget without evicting anything drawn in `frame`; nullopt if
  // they cannot fit. Nothing changes until the caller erases the victims.
  std::optional<std::vector<TileKey>> roomFor(std::uint64_t more, std::uint64_t frame) const;
  // Tiles to evict so that what is held fits the budget (after a budget
  // change), sparing those drawn in `frame`.
  std::vector<TileKey> overBudget(std::uint64_t frame) const { return victims(0, frame, true); }
  void insert(const TileKey& key, std::uint64_t bytes, std::uint64_t frame);
  void erase(const TileKey& key);
  // The tile is never evicted from now on (whether or not held yet; a
  // rebuild keeps it pinned). Its bytes still count in the budget.
  void pin(const TileKey& key) { pinned_.insert(key.code()); }
  bool pinned(const TileKey& key) const { return pinned_.count(key.code()) != 0; }
  void chargeShared(std::uint64_t bytes) { bytes_ += bytes; }

private:
  struct Entry {
    TileKey key;
    std::uint64_t bytes = 0;
    std::uint64_t lastUsed = 0;
  };
  std::vector<TileKey> victims(std::uint64_t more, std::uint64_t frame, bool partial) const;
  std::uint64_t budget_;
  std::uint64_t bytes_ = 0;
  std::unordered_map<std::uint64_t, Entry> tiles_;
  std::unordered_set<std::uint64_t> pinned_;
};

} // namespace terrain
