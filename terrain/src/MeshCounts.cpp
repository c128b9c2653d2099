#include <terrain/MeshCounts.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace terrain {

bool MeshCounts::whole(const TileKey& key) const {
  return !grid_ || rtin::fits(grid_->tileSize + 1, grid_->validX(key), grid_->validY(key));
}

void MeshCounts::addRatios(const TileKey& key, const Entry& e, double sign) {
  if (!whole(key)) {
    return; // edge tiles draw their full grid: they say nothing of the level's whole tiles
  }
  if (levels_.size() <= std::size_t(key.level)) {
    levels_.resize(std::size_t(key.level) + 1);
  }
  LevelRatios& l = levels_[std::size_t(key.level)];
  for (int b = 0; b < rtin::kBands; ++b) {
    l.sum[std::size_t(b)] += sign * double(e.triangles[std::size_t(b)]) / double(e.full);
  }
  l.tiles += sign > 0 ? 1 : -1;
}

void MeshCounts::record(const TileKey& key, std::int64_t full, const rtin::BandTriangles& triangles, bool local) {
  if (full <= 0 || key.level < 0) {
    return;
  }
  const Entry e{triangles, full, local};
  auto [it, added] = counts_.emplace(key.code(), e);
  if (!added) {
    if (!local || it->second.local) {
      return; // a tile's counts do not change: the first record stands, unless this rank counted it itself
    }
    addRatios(key, it->second, -1);
    it->second = e;
  }
  addRatios(key, e, +1);
  if (local && queueing_) {
    new_.push_back({key, full, triangles});
  }
}

const rtin::BandTriangles* MeshCounts::find(const TileKey& key) const {
  const auto it = counts_.find(key.code());
  return it == counts_.end() ? nullptr : &it->second.triangles;
}

bool MeshCounts::countedHere(const TileKey& key) const {
  const auto it = counts_.find(key.code());
  return it != counts_.end() && it->second.local;
}

std::int64_t MeshCounts::triangles(const TileKey& key, std::int64_t full, double tolerance) const {
  const std::size_t band = std::size_t(rtin::bandFor(tolerance));
  if (const rtin::BandTriangles* t = find(key)) {
    return (*t)[band];
  }
  if (whole(key) && key.level >= 0 && std::size_t(key.level) < levels_.size() &&
      levels_[std::size_t(key.level)].tiles > 0) {
    const LevelRatios& l = levels_[std::size_t(key.level)];
    return std::llround(double(full) * l.sum[band] / l.tiles);
  }
  return full;
}

void MeshCounts::setQueueing(bool on) {
  queueing_ = on;
  if (!on) {
    new_.clear();
  }
}

std::vector<MeshCounts::Record> MeshCounts::takeNew(std::size_t most) {
  if (new_.size() <= most) {
    return std::exchange(new_, {});
  }
  std::vector<Record> out(new_.begin(), new_.begin() + std::ptrdiff_t(most));
  new_.erase(new_.begin(), new_.begin() + std::ptrdiff_t(most));
  return out;
}

bool MeshCounts::plausible(const TileKey& key, std::int64_t full, const rtin::BandTriangles& triangles) const {
  if (triangles[0] > full) {
    return false;
  }
  const bool isWhole = whole(key);
  for (int b = 0; b < rtin::kBands; ++b) {
    const std::uint32_t t = triangles[std::size_t(b)];
    if (t < 10 || (b > 0 && t > triangles[std::size_t(b) - 1]) || (!isWhole && t != full)) {
      return false;
    }
  }
  return true;
}

} // namespace terrain
