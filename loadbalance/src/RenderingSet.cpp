#include <loadbalance/RenderingSet.h>

#include <algorithm>

namespace loadbalance {

Frame frameOf(const std::vector<terrain::RenderTile>& tiles, bool strips, int width, int height,
              const terrain::TileStore* store, int parts) {
  Frame f;
  parts = std::clamp(parts, 1, kMaxTileParts);
  f.length = strips ? width : int(tiles.size()) * parts;
  f.columns = strips;
  f.tiles.reserve(tiles.size());
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    const terrain::RenderTile& t = tiles[i];
    Tile tile;
    tile.key = t.key.code();
    tile.triangles = double(t.triangles);
    tile.begin = strips ? std::clamp(t.rect.x0, 0, width) : int(i) * parts;
    tile.end = strips ? std::clamp(t.rect.x1, 0, width) : int(i + 1) * parts;
    if (strips && !(t.rect.y0 < height && t.rect.y1 > 0)) {
      tile.end = tile.begin; // no row of the viewport: no strip draws it (ParallelRenderer::share), none pays
    }
    const terrain::TileEntry* entry = store != nullptr ? store->find(t.key) : nullptr;
    tile.bytes = entry != nullptr ? double(entry->storedBytes) : 0.0;
    tile.pixels = terrain::footprintWithin(t, {0, 0, width, height});
    f.tiles.push_back(tile);
  }
  return f;
}

void forEachPartIn(std::int64_t from, std::int64_t to, int parts,
                   const std::function<void(std::size_t, const terrain::RenderTile::Part&)>& visit) {
  for (std::int64_t i = std::max(from, std::int64_t{0}) / parts; i * parts < to; ++i) {
    const terrain::RenderTile::Part part{int(std::max(from - i * parts, std::int64_t{0})),
                                         int(std::min(to - i * parts, std::int64_t{parts})), parts};
    if (part.end > part.begin) {
      visit(std::size_t(i), part);
    }
  }
}

std::vector<double> drawnTriangles(const Frame& frame, const std::vector<int>& bounds) {
  std::vector<double> drawn(bounds.empty() ? 0 : bounds.size() - 1, 0.0);
  for (const Tile& t : frame.tiles) {
    for (std::size_t k = 0; k < drawn.size(); ++k) {
      drawn[k] += drawnOf(t, bounds[k], bounds[k + 1], frame.columns);
    }
  }
  return drawn;
}

} // namespace loadbalance
