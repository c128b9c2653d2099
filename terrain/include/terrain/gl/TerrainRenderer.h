#pragma once
// TerrainRenderer: draws a store's rendering set with OpenGL 4.5 core.
//
// Per frame: select (LOD + culling against what the GPU holds), upload at
// most `uploadBytesPerFrame` of tiles that the RAM pool already has, hand the
// rest of the fetch list to the pool's loaders, draw, read back. It never
// waits for the disk: a tile that is not on the GPU is drawn from its nearest
// resident ancestor until it arrives.
//
// Precision: vertices are stored relative to their tile's centre (float);
// each tile's model-view-projection is computed in double from the camera
// and that centre, so a camera 2 m above a 1000 km mosaic does not jitter.
// Depth is reversed-Z into a float buffer (see Camera.h).
//
// The GPU cache holds one mesh per tile within a byte budget, least recently
// drawn evicted first. A tile on the GPU is compact so that the budget buys
// detail: a float position a vertex (MeshBuilder.h's mesh) and an RGBA8
// colour texel a grid sample (its shading baked at upload, Shading.h), 16
// bytes a sample, and no indices of its own: every tile of the
// same shape (samples across and down) draws with one shared index buffer,
// 16-bit where the vertices allow. One thread (the context's) uses a renderer.
// It holds references to the context's `gl`, the store and the cache, which must
// outlive it; it deletes its GL objects when destroyed, so the context must still be
// current then.

#include <terrain/Camera.h>
#include <terrain/FrameStats.h>
#include <terrain/GeoFrame.h>
#include <terrain/GpuCachePolicy.h>
#include <terrain/Image.h>
#include <terrain/LodSelector.h>
#include <terrain/MeshBuilder.h>
#include <terrain/MeshCounts.h>
#include <terrain/Result.h>
#include <terrain/TileCache.h>
#include <terrain/gl/GlFunctions.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

namespace terrain::gl {

// How a renderer selects and draws: threshold and budgets, colours, meshes, read-back.
// Given with each call, so each frame may change them.
struct RenderOptions {
  SelectionOptions selection;                // pixel threshold and budgets
  std::uint64_t gpuBudgetBytes = 1ull << 30; // meshes held on the GPU
  // Most mesh bytes uploaded per frame (at least one tile), so a frame never
  // stalls on uploads: 16 MiB is ~180 leaf meshes of 64-cell tiles.
  std::uint64_t uploadBytesPerFrame = 16ull << 20;
  bool lodColours = false; // colour tiles by level instead of height
  // Rank colours (thesis fig. 5.12), from an 8-colour palette: `tint` >= 0
  // tints every tile drawn; `tints`, when set, is asked once per draw for
  // the drawn tiles' colours (perTile, -1: none), for the colours of the
  // parts of whole tiles cut between ranks (cuts, per tile as perTile: its
  // runs in order, each to `end` of `parts` units of its triangles, as
  // RenderTile::Part; empty: perTile's) or for sort-first strip bounds
  // (strips: N + 1 columns, N <= 8; each pixel takes its strip's).
  int tint = -1;
  struct Tints {
    struct Cut {
      int end = 0, tint = -1;
    };
    std::vector<int> perTile;
    std::vector<std::vector<Cut>> cuts;
    int parts = 1;
    std::vector<int> strips;
  };
  std::function<Tints(const std::vector<RenderTile>&)> tints;
  bool tileBounds = false; // draw tile outlines
  bool wireframe = false;
  bool readDepth = false;       // also read the depth buffer back
  bool freezeSelection = false; // draw the previous frame's rendering set again (inspect LOD and culling)
  // Adaptive meshes (Rtin.h): a whole tile is drawn with the coarsest mesh
  // within its selection slack (RenderTile::tolerance), from a band of
  // tolerances 0 and 2^-7 .. 2^16 m, built when first wanted and kept (at
  // most kMeshBands per tile, within the GPU budget). false: full grids.
  bool adaptiveMeshes = true;
  // Count each drawn tile's fragments that pass the depth test (an
  // occlusion query per tile): what its fill really cost this rank.
  bool measureFill = false;
};

using terrain::FrameStats;
using terrain::Image;

// What prepare() did: the GPU side of a frame.
struct PrepareStats {
  double uploadMs = 0;
  int uploads = 0;                   // meshes uploaded
  int rebuilds = 0;                  // meshes rebuilt with a neighbour's samples
  int meshes = 0;                    // adaptive meshes built (index buffers of a tolerance band)
  std::size_t fetchPending = 0;      // wanted tiles not on the GPU after this frame's uploads
  std::size_t neighboursPending = 0; // same-level neighbours asked for, for normals across borders
};

// What prime() loaded before the first frame.
struct PrimeStats {
  int levels = 0;          // levels 0 .. levels - 1 are on the GPU whole, for good
  int tiles = 0;           // their tiles
  std::uint64_t bytes = 0; // their meshes
  double ms = 0;           // the wait, reads and uploads
  std::size_t failed = 0;  // of those tiles, how many could not be read (their areas may show nothing)
};

// What draw() drew.
struct DrawStats {
  double drawMs = 0;
  std::int64_t triangles = 0;
  int tiles = 0;         // tiles drawn, substitutes included
  int substitutions = 0; // tiles drawn from a resident ancestor's sub-grid
  int missing = 0;       // tiles with no resident ancestor at all (not drawn)
  // With RenderOptions::measureFill: the fragments that passed the depth
  // test, in all and per tile drawn (its index in the tiles drawn;
  // substitutes under the tile they stand in for), in drawing order.
  std::int64_t fragments = -1;
  std::vector<std::pair<std::size_t, std::uint32_t>> tileFragments;
};

class TerrainRenderer {
public:
  static Result<std::unique_ptr<TerrainRenderer>> create(const Functions& gl, const TileStore& store, TileCache& cache,
                                                         int width, int height);
  ~TerrainRenderer();
  TerrainRenderer(const TerrainRenderer&) = delete;
  TerrainRenderer& operator=(const TerrainRenderer&) = delete;

  // One frame on one rank, the composition of the stages below: select
  // against what the GPU holds (the set is clamped to 3/4 of the GPU budget
  // so that parents and arriving children fit together), prepare, clear,
  // draw the whole viewport, read back.
  FrameStats render(const Camera& camera, const RenderOptions& options, Image* out = nullptr);

  // The stages, for callers that split a frame (the parallel frame loop).
  // prepare() starts a frame: the `draw` tiles are marked as drawn in it
  // (never evicted during it), at most `uploadBytesPerFrame` of `fetch`
  // (highest priority first) that the RAM pool holds go to the GPU, meshes
  // whose neighbours arrived are rebuilt, and the rest of `fetch`, with the
  // same-level neighbours that drawn meshes still lack, is handed to the
  // pool's loaders. It never waits for the disk.
  PrepareStats prepare(const std::vector<RenderTile>& draw, const std::vector<FetchRequest>& fetch,
                       const RenderOptions& options);
  // What to fetch to draw `tiles` exactly: each tile not on the GPU (by its
  // screen error) and, ahead of them, the coarsest missing ancestors, so
  // that something can stand in meanwhile.
  std::vector<FetchRequest> fetchFor(const std::vector<RenderTile>& tiles) const;
  // Clears `window` (colour to the sky, depth to 0: infinitely far).
  void clear(const ScreenRect& window);
  // Draws `tiles` into `window` of the full viewport (scissored: the full
  // camera's projection, so a window's pixels are exactly the full frame's).
  // A tile not on the GPU is drawn from its nearest resident ancestor,
  // restricted to the tile's area (a sub-grid of the ancestor's mesh), so
  // shares of a rendering set never overlap and nothing is left out.
  DrawStats draw(const Camera& camera, const std::vector<RenderTile>& tiles, const ScreenRect& window,
                 const RenderOptions& options);
  // Reads `rect` of the frame back: colour, and depth if asked; top row first.
  Image readBack(const ScreenRect& rect, bool depth) const;
  // Which blocks of `rect` hold drawn pixels (depth > 0), computed on the
  // GPU so only the mask is read back: ceil(w / block) x ceil(h / block)
  // flags, top row of blocks first, blocks counted from the rect's top-left
  // corner (the last column and row may be partial). block: a multiple of
  // 8, at least 16 (others are rounded up).
  std::vector<std::uint8_t> occupancy(const ScreenRect& rect, int block = 16) const;
  const GpuCachePolicy& gpuCache() const { return policy_; }
  // This renderer's RAM-pool hits and misses per level and bytes read since
  // the last call (or since it was made), and what the GPU cache and the pool
  // hold now, into `stats`: the per-frame cache figures of every frame loop.
  void cacheCountsInto(FrameStats& stats);
  int width() const { return width_; }
  int height() const { return height_; }

  // Before the first frame: reads and uploads the coarsest whole levels
  // whose meshes fit `budgetBytes` (and a quarter of the GPU budget), and
  // keeps them on the GPU for good, so that every frame, the first
  // included, draws all the visible terrain at some level. The one call
  // that waits for the disk; 0 bytes: none.
  PrimeStats prime(std::uint64_t budgetBytes, const RenderOptions& options);

  // Renders until everything the view wants is on the GPU (reference
  // renderings, tests), then once more; the wait is in fetchWaitMs.
  FrameStats renderComplete(const Camera& camera, const RenderOptions& options, Image* out = nullptr,
                            int maxFrames = 1000);
  // After renderComplete: "" when its frame had every tile it wanted, else
  // why not when no read failed (the tiles wanted do not fit the GPU or RAM
  // budget): what was left out and how full each budget was, naming the
  // keys to raise. A read that failed is the pool's errors(), not this.
  const std::string& incomplete() const { return incomplete_; }
  // Why `pending` wanted tiles (`substituted` drawn from coarser ones,
  // `missing` not drawn) are not on the GPU when no read failed, and which
  // budget to raise (`evicted`: the RAM pool evicted tiles while they were
  // waited for): renderComplete's message, and a parallel rank's for its share.
  std::string lackingBudget(std::size_t pending, int substituted, int missing, const RenderOptions& options,
                            bool evicted) const;

  const LodSelector& selector() const { return selector_; }
  // What the adaptive meshes of the tiles this renderer has uploaded draw
  // per band (MeshCounts.h); render() costs its rendering set with them
  // when meshes are adaptive. A parallel run's rank 0 adds the other ranks'.
  MeshCounts& meshCounts() { return meshCounts_; }
  const MeshCounts& meshCounts() const { return meshCounts_; }
  // Copies the last frame into `framebuffer` (0: a window's), scaled to w x h.
  void blitTo(std::uint32_t framebuffer, int w, int h) const;
  std::uint64_t gpuBytes() const { return policy_.bytes(); }
  // Tile meshes as this renderer builds them for upload (its store's frame and tile table).
  const MeshBuilder& meshBuilder() const { return meshBuilder_; }

private:
  TerrainRenderer(const Functions& gl, const TileStore& store, TileCache& cache, int width, int height);
  Result<void> init();
  struct SharedIndices {
    std::uint32_t ibo = 0;
    std::int32_t count = 0;
    std::uint32_t type = 0; // GL_UNSIGNED_SHORT or GL_UNSIGNED_INT
  };
  const SharedIndices& indicesFor(int vx, int vy);
  // One adaptive mesh of a tile: its own indices into the tile's vertices.
  struct Band {
    int band = 0;
    std::uint32_t ibo = 0;
    std::int32_t count = 0; // indices (skirt along the mesh's border included)
    std::uint32_t type = 0; // GL_UNSIGNED_SHORT or GL_UNSIGNED_INT
    std::uint64_t bytes = 0;
    std::uint64_t lastUsed = 0; // frame
  };
  static constexpr int kMeshBands = 3; // adaptive meshes kept per tile
  struct GpuTile {
    std::uint32_t vao = 0, vbo = 0;
    std::uint32_t shade = 0; // RGBA8 texture, a texel per grid sample (Shading.h)
    const SharedIndices* indices = nullptr;
    int validX = 0, validY = 0;
    unsigned missing = 0; // Mesh::missing: rebuilt once those neighbours are resident
    glm::dvec3 origin{0.0};
    std::uint64_t bytes = 0;                               // positions and colours (and bands: policy_ holds all)
    std::shared_ptr<const std::vector<float>> splitErrors; // null: full grid only
    std::vector<Band> bands;
  };
  // The tile's mesh of `band`, built now if it is not (nullptr: no room).
  const Band* meshBand(GpuTile& tile, const TileKey& key, int band);
  // The coarsest mesh at hand within `tolerance` (nullptr: the full grid).
  static const Band* bestBand(const GpuTile& tile, double tolerance);
  std::uint64_t tileBytes(const GpuTile& tile) const;
  MeshBuilder::Neighbours residentNeighbours(const TileKey& key) const;
  void upload(const Tile& tile);
  void release(const TileKey& key);
  // Makes room for `need` more bytes without evicting this frame's tiles; false if it cannot.
  bool makeRoom(std::uint64_t need);
  // The tile, or its nearest ancestor, on the GPU (nullptr: none).
  const GpuTile* drawable(const TileKey& key, TileKey& found) const;
  // draw's stages: the GL state and the frame's uniforms; one part of a
  // tile (`key`: the tile drawn for rt, itself or an ancestor), its
  // vertex array bound; the state left as found and the fill queries read.
  void beginDraw(const ScreenRect& window, const RenderOptions& options, bool decorated);
  void drawPart(const GpuTile& tile, const TileKey& key, const RenderTile& rt, const RenderTile::Part& part,
                bool adaptive, DrawStats& stats) const;
  void endDraw(bool measureFill, DrawStats& stats);

  const Functions& gl_;
  const TileStore& store_;
  TileCache& cache_;
  GeoFrame frame_;
  LodSelector selector_;
  MeshBuilder meshBuilder_; // holds selector_'s table
  MeshCounts meshCounts_;
  int width_, height_;
  int consumer_ = 0;
  static constexpr int kMinBlock = 16; // the occupancy mask's smallest block
  static constexpr int kCell = 8;      // its first pass's cell side (CELL in the shader)
  std::uint32_t fbo_ = 0, colour_ = 0, depth_ = 0;
  std::uint32_t cellFbo_ = 0, cells_ = 0, maskFbo_ = 0, mask_ = 0, emptyVao_ = 0;
  std::uint32_t cellProgram_ = 0, blockProgram_ = 0;
  std::vector<std::uint32_t> queries_; // occlusion queries, one per tile drawn, grown as needed
  std::int32_t uCellWindow_ = -1, uBlockCells_ = -1, uBlockRows_ = -1;
  std::uint32_t frontFace_ = 0x0900; // GL_CW, set from the store's frame
  struct TerrainProgram {
    std::uint32_t id = 0;
    std::int32_t uMvp = -1, uLevel = -1, uFlags = -1, uTint = -1, uStrips = -1, uStripCount = -1, uGrid = -1;
  };
  Result<TerrainProgram> buildTerrainProgram(bool decorated) const;
  TerrainProgram programs_[2];                // plain, decorated
  const TerrainProgram* program_ = programs_; // the draw's
  std::unordered_map<std::uint64_t, GpuTile> gpu_;
  std::unordered_map<std::uint64_t, SharedIndices> shapes_; // by vx << 32 | vy; never evicted
  GpuCachePolicy policy_{1ull << 30};
  std::uint64_t frameNumber_ = 0;
  CacheStats lastStats_;
  RenderingSet lastSet_;
  std::size_t lastNeighboursPending_ = 0;
  bool haveLastSet_ = false;
  std::string incomplete_;                     // renderComplete's frame: what it lacked ("" if nothing)
  mutable std::uint64_t largestTileBytes_ = 0; // of the finest level's meshes (lackingBudget's estimate)
};

} // namespace terrain::gl
