#include <parallel/render/RankRenderer.h>

#include <algorithm>

namespace parallel {

terrain::RenderingSet GlRankRenderer::select(const terrain::Camera& camera) {
  return renderer_.selector().select(camera, options_.selection, {},
                                     options_.adaptiveMeshes ? &renderer_.meshCounts() : nullptr);
}

terrain::gl::PrepareStats GlRankRenderer::prepare(const std::vector<terrain::RenderTile>& share) {
  return renderer_.prepare(share, renderer_.fetchFor(share), options_);
}

std::string GlRankRenderer::settle(const std::vector<terrain::RenderTile>& share) {
  const terrain::CacheStats before = cache_.stats();
  std::size_t pending = 0;
  terrain::settle(cache_, 1000, [&] {
    const terrain::gl::PrepareStats p = prepare(share);
    pending = p.fetchPending;
    return terrain::SettleStep{p.fetchPending == 0 && p.neighboursPending == 0 && p.uploads == 0 && p.rebuilds == 0,
                               p.uploads > 0 || p.rebuilds > 0, p.fetchPending + p.neighboursPending};
  });
  const terrain::CacheStats after = cache_.stats();
  if (pending == 0 || after.failures > 0) { // a failed read is the pool's error (TerrainRenderer::renderComplete)
    return "";
  }
  return renderer_.lackingBudget(pending, 0, 0, options_, after.evictions > before.evictions);
}

terrain::gl::DrawStats GlRankRenderer::draw(const terrain::Camera& camera,
                                            const std::vector<terrain::RenderTile>& share,
                                            const terrain::ScreenRect& window, const DrawRequest& request) {
  terrain::gl::RenderOptions o = options_;
  o.wireframe = request.wireframe;
  o.lodColours = request.lodColours;
  o.tileBounds = request.tileBounds;
  o.tint = request.tint;
  o.measureFill = request.measureFill;
  return renderer_.draw(camera, share, window, o);
}

Holdings GlRankRenderer::holdings() const {
  const terrain::CacheStats cs = cache_.stats();
  return Holdings{cs.loads, cs.reads, cache_.residentTiles(), cache_.residentBytes()};
}

std::vector<std::uint64_t> GlRankRenderer::heldTiles() const {
  std::vector<std::uint64_t> held = cache_.residentKeys();
  for (const terrain::TileKey& k : renderer_.gpuCache().held()) {
    held.push_back(k.code());
  }
  std::sort(held.begin(), held.end());
  held.erase(std::unique(held.begin(), held.end()), held.end());
  return held;
}

} // namespace parallel
