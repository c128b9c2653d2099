#include <app/RankColours.h>

#include <loadbalance/RenderingSet.h>

namespace app {

RankColourPreview previewRankColours(const std::vector<terrain::RenderTile>& tiles, parallel::Mode mode,
                                     loadbalance::Balancer& balancer, int ranks, int tileParts, int width, int height) {
  RankColourPreview out;
  const bool strips = mode == parallel::Mode::SortFirst;
  // Sort-last cuts tiles into parts as a parallel run would (tile_parts).
  const int parts = strips ? 1 : tileParts;
  const loadbalance::Frame f = loadbalance::frameOf(tiles, strips, width, height, nullptr, parts);
  const std::vector<int> bounds = balancer.split(f, ranks);
  out.triangles = loadbalance::drawnTriangles(f, bounds);
  terrain::gl::RenderOptions::Tints& tints = out.tints;
  if (strips) {
    tints.strips = bounds;
    return out;
  }
  // Each tile's runs, rank by rank: a tile within one range is that rank's.
  tints.parts = parts;
  tints.perTile.assign(tiles.size(), -1);
  tints.cuts.assign(tiles.size(), {});
  for (int k = 0; k < ranks; ++k) {
    loadbalance::forEachPartIn(bounds[std::size_t(k)], bounds[std::size_t(k) + 1], parts,
                               [&](std::size_t i, const terrain::RenderTile::Part& part) {
                                 if (part.whole()) {
                                   tints.perTile[i] = k;
                                 } else {
                                   tints.cuts[i].push_back({part.end, k});
                                 }
                               });
  }
  return out;
}

} // namespace app
