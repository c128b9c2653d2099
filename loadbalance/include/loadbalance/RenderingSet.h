#pragma once
// A frame's rendering set (terrain's types) on the balancer's axis, for the
// frame loop and the viewer.

#include <loadbalance/Balancer.h>

#include <terrain/LodSelector.h>
#include <terrain/TileStore.h>

#include <cstdint>
#include <functional>
#include <vector>

namespace loadbalance {

// Most units a sort-last tile can be cut into.
constexpr int kMaxTileParts = 64;

// `tiles` (in the set's Z order) as a Frame's length and tiles: sort-first
// (`strips`) over the columns 0 .. width, each tile on its screen
// rectangle's columns; sort-last `parts` units per tile (1 .. kMaxTileParts:
// a range may end inside a tile, each rank then drawing its part of the
// tile's triangles, terrain::RenderTile::Part). Pixels: its footprint
// within the width x height viewport (terrain::footprintWithin). Stored
// bytes from `store`'s index when given (0 otherwise). Bounds, reports and
// the fetch model are the caller's.
Frame frameOf(const std::vector<terrain::RenderTile>& tiles, bool strips, int width, int height,
              const terrain::TileStore* store = nullptr, int parts = 1);
// The parts of the set's tiles that units [from, to) of sort-last's axis
// hold, `parts` units a tile, in order: visit(tile's index, its part);
// empty parts are skipped.
void forEachPartIn(std::int64_t from, std::int64_t to, int parts,
                   const std::function<void(std::size_t, const terrain::RenderTile::Part&)>& visit);
// The triangles each part of `bounds` draws: a strip those of every tile
// it meets, a range its part of each.
std::vector<double> drawnTriangles(const Frame& frame, const std::vector<int>& bounds);

} // namespace loadbalance
