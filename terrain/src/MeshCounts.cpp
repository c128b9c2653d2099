#include <terrain/MeshCounts.h>

#include <cmath>
#include <utility>

namespace terrain {

void MeshCounts::record(const TileKey& key, std::int64_t full, const rtin::BandTriangles& triangles) {
  if (full <= 0 || key.level < 0 || !counts_.emplace(key.code(), triangles).second) {
    return;
  }
  if (levels_.size() <= std::size_t(key.level)) {
    levels_.resize(std::size_t(key.level) + 1);
  }
  LevelRatios& l = levels_[std::size_t(key.level)];
  for (int b = 0; b < rtin::kBands; ++b) {
    l.sum[std::size_t(b)] += double(triangles[std::size_t(b)]) / double(full);
  }
  ++l.tiles;
  new_.push_back({key, full, triangles});
}

const rtin::BandTriangles* MeshCounts::find(const TileKey& key) const {
  const auto it = counts_.find(key.code());
  return it == counts_.end() ? nullptr : &it->second;
}

std::int64_t MeshCounts::triangles(const TileKey& key, std::int64_t full, double tolerance) const {
  const std::size_t band = std::size_t(rtin::bandFor(tolerance));
  if (const rtin::BandTriangles* t = find(key)) {
    return (*t)[band];
  }
  if (key.level >= 0 && std::size_t(key.level) < levels_.size() && levels_[std::size_t(key.level)].tiles > 0) {
    const LevelRatios& l = levels_[std::size_t(key.level)];
    return std::llround(double(full) * l.sum[band] / l.tiles);
  }
  return full;
}

std::vector<MeshCounts::Record> MeshCounts::takeNew() { return std::exchange(new_, {}); }

bool MeshCounts::plausible(std::int64_t full, const rtin::BandTriangles& triangles) {
  if (triangles[0] > full) {
    return false;
  }
  for (int b = 0; b < rtin::kBands; ++b) {
    if (triangles[std::size_t(b)] < 18 || (b > 0 && triangles[std::size_t(b)] > triangles[std::size_t(b) - 1])) {
      return false;
    }
  }
  return true;
}

} // namespace terrain
