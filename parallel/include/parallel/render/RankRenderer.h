#pragma once
// RankRenderer: what one rank's part of a parallel frame (RankFrame) needs
// of its renderer, and nothing more: select the frame's rendering set,
// prepare (upload) and settle a share, clear, draw a share into a window,
// mark the drawn blocks, read pixels back, and the figures of its caches.
// GlRankRenderer implements it over terrain::gl::TerrainRenderer and its
// TileCache; tests implement it on the CPU, so the whole parallel frame runs
// in-process (InProcessCluster) with no GL at all.
//
// One object per rank, called from that rank's thread only.

#include <terrain/Camera.h>
#include <terrain/FrameStats.h>
#include <terrain/Image.h>
#include <terrain/LodSelector.h>
#include <terrain/MeshCounts.h>
#include <terrain/TileCache.h>
#include <terrain/gl/TerrainRenderer.h>

#include <cstdint>
#include <string>
#include <vector>

namespace parallel {

// How a share is drawn this frame (the header's toggles, the rank's tint).
struct DrawRequest {
  bool wireframe = false;
  bool lodColours = false;
  bool tileBounds = false;
  int tint = -1;            // rank colours: every tile tinted with this rank's colour; -1: none
  bool measureFill = false; // count each tile's fragments (fill = "fragments")
};

// What a rank's caches hold and have done, for its balancing report.
struct Holdings {
  std::int64_t loads = 0;          // tiles the RAM pool has loaded since it was made
  std::int64_t reads = 0;          // device reads they took
  std::size_t residentTiles = 0;   // in the RAM pool now
  std::uint64_t residentBytes = 0; // of those
};

class RankRenderer {
public:
  virtual ~RankRenderer() = default;
  // The frame's rendering set from the camera and the run's options alone
  // (no GPU residency enters it): the same tiles on every rank, costed with
  // this rank's mesh counts.
  virtual terrain::RenderingSet select(const terrain::Camera& camera) = 0;
  // Starts the frame of `share`: uploads what has arrived, asks the loaders
  // for the rest; never waits for the disk.
  virtual terrain::gl::PrepareStats prepare(const std::vector<terrain::RenderTile>& share) = 0;
  // Brings `share` (and the neighbours its normals use) onto the GPU, or
  // until nothing more can arrive: waits. Returns "" when the share is on
  // the GPU or a read failed (the pool's errors say which), else why not:
  // the budgets cannot hold it, and which to raise.
  virtual std::string settle(const std::vector<terrain::RenderTile>& share) = 0;
  virtual void clear(const terrain::ScreenRect& window) = 0;
  virtual terrain::gl::DrawStats draw(const terrain::Camera& camera, const std::vector<terrain::RenderTile>& share,
                                      const terrain::ScreenRect& window, const DrawRequest& request) = 0;
  // TerrainRenderer::occupancy: the blocks of `rect` that hold drawn pixels.
  virtual std::vector<std::uint8_t> occupancy(const terrain::ScreenRect& rect, int block) = 0;
  virtual terrain::Image readBack(const terrain::ScreenRect& rect, bool depth) = 0;

  // A failure of the store that ends the run (TileCache::fatalError); empty: none.
  virtual std::string fatalError() = 0;
  // The frame's cache figures (hits, misses, bytes read, what the caches hold) into `stats`.
  virtual void cacheCountsInto(terrain::FrameStats& stats) = 0;
  virtual Holdings holdings() const = 0;
  // The keys of every tile this rank holds, on the GPU or in RAM, sorted and unique.
  virtual std::vector<std::uint64_t> heldTiles() const = 0;
  virtual terrain::MeshCounts& meshCounts() = 0;
  virtual const terrain::TileTable& table() const = 0;
  virtual const terrain::TileStore* store() const = 0; // tile sizes for the balancers; null: none
};

// RankRenderer over the GL renderer and its RAM pool, with the run's render
// options (selection, budgets, meshes; the draw toggles come per frame).
// Holds references to `renderer` and `cache`, which must outlive it.
class GlRankRenderer final : public RankRenderer {
public:
  GlRankRenderer(terrain::gl::TerrainRenderer& renderer, terrain::TileCache& cache,
                 const terrain::gl::RenderOptions& options)
      : renderer_(renderer), cache_(cache), options_(options) {}
  terrain::RenderingSet select(const terrain::Camera& camera) override;
  terrain::gl::PrepareStats prepare(const std::vector<terrain::RenderTile>& share) override;
  std::string settle(const std::vector<terrain::RenderTile>& share) override;
  void clear(const terrain::ScreenRect& window) override { renderer_.clear(window); }
  terrain::gl::DrawStats draw(const terrain::Camera& camera, const std::vector<terrain::RenderTile>& share,
                              const terrain::ScreenRect& window, const DrawRequest& request) override;
  std::vector<std::uint8_t> occupancy(const terrain::ScreenRect& rect, int block) override {
    return renderer_.occupancy(rect, block);
  }
  terrain::Image readBack(const terrain::ScreenRect& rect, bool depth) override {
    return renderer_.readBack(rect, depth);
  }
  std::string fatalError() override { return cache_.fatalError(); }
  void cacheCountsInto(terrain::FrameStats& stats) override { renderer_.cacheCountsInto(stats); }
  Holdings holdings() const override;
  std::vector<std::uint64_t> heldTiles() const override;
  terrain::MeshCounts& meshCounts() override { return renderer_.meshCounts(); }
  const terrain::TileTable& table() const override { return renderer_.selector().table(); }
  const terrain::TileStore* store() const override { return &cache_.store(); }

private:
  terrain::gl::TerrainRenderer& renderer_;
  terrain::TileCache& cache_;
  terrain::gl::RenderOptions options_;
};

} // namespace parallel
