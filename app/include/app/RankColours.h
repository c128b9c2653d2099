#pragma once
// The viewer's rank colours without a parallel run (parterra-view key 4):
// what `ranks` ranks would each draw of a rendering set, split by a balancer
// that needs no history (static, lod-aware), as tints for the renderer and
// the triangles per rank. Sort-first tints by strip; sort-last cuts tiles
// into `tileParts` units as a parallel run does (loadbalance::frameOf), so a
// tile cut between ranks shows each rank's run of its triangles. Pure.

#include <parallel/Mode.h>

#include <loadbalance/Balancer.h>

#include <terrain/LodSelector.h>
#include <terrain/gl/TerrainRenderer.h>

#include <vector>

namespace app {

// What previewRankColours gives: the renderer's tints and each rank's triangles.
struct RankColourPreview {
  terrain::gl::RenderOptions::Tints tints;
  std::vector<double> triangles; // per rank
};

RankColourPreview previewRankColours(const std::vector<terrain::RenderTile>& tiles, parallel::Mode mode,
                                     loadbalance::Balancer& balancer, int ranks, int tileParts, int width, int height);

} // namespace app
