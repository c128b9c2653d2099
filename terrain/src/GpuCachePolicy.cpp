#include <terrain/GpuCachePolicy.h>

#include <algorithm>

namespace terrain {

std::vector<TileKey> GpuCachePolicy::held() const {
  std::vector<TileKey> keys;
  keys.reserve(tiles_.size());
  for (const auto& [code, e] : tiles_) {
    keys.push_back(e.key);
  }
  return keys;
}

void GpuCachePolicy::touch(const TileKey& key, std::uint64_t frame) {
  if (auto it = tiles_.find(key.code()); it != tiles_.end()) {
    it->second.lastUsed = std::max(it->second.lastUsed, frame);
  }
}

std::vector<TileKey> GpuCachePolicy::victims(std::uint64_t more, std::uint64_t frame, bool partial) const {
  std::vector<const Entry*> candidates;
  for (const auto& [code, e] : tiles_) {
    if (e.lastUsed < frame && pinned_.count(code) == 0) {
      candidates.push_back(&e);
    }
  }
  // Least recently drawn first; ties by key, so every rank evicts alike.
  std::sort(candidates.begin(), candidates.end(), [](const Entry* a, const Entry* b) {
    return a->lastUsed != b->lastUsed ? a->lastUsed < b->lastUsed : a->key.code() < b->key.code();
  });
  std::vector<TileKey> out;
  std::uint64_t held = bytes_;
  for (const Entry* e : candidates) {
    if (held + more <= budget_) {
      break;
    }
    held -= e->bytes;
    out.push_back(e->key);
  }
  if (!partial && held + more > budget_) {
    return {};
  }
  return out;
}

std::optional<std::vector<TileKey>> GpuCachePolicy::roomFor(std::uint64_t more, std::uint64_t frame) const {
  if (bytes_ + more <= budget_) {
    return std::vector<TileKey>{};
  }
  std::vector<TileKey> v = victims(more, frame, false);
  if (v.empty()) {
    return std::nullopt;
  }
  return v;
}

void GpuCachePolicy::insert(const TileKey& key, std::uint64_t bytes, std::uint64_t frame) {
  erase(key);
  tiles_[key.code()] = Entry{key, bytes, frame};
  bytes_ += bytes;
}

void GpuCachePolicy::erase(const TileKey& key) {
  if (auto it = tiles_.find(key.code()); it != tiles_.end()) {
    bytes_ -= it->second.bytes;
    tiles_.erase(it);
  }
}

} // namespace terrain
