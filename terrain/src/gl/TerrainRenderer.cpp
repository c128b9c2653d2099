// TerrainRenderer's stage API and its orchestration: set-up, fetchFor,
// prepare (uploads within the budget), clear, draw, render. The GPU mesh and
// band cache is in GpuResidency.cpp, read-back and the ROI mask pass in
// ReadBack.cpp, the CPU mesh building in MeshBuilder (terrain core).
#include <terrain/gl/TerrainRenderer.h>

#include <terrain/gl/Palette.h>

#include <terrain/Rtin.h>
#include <terrain/gl/Shaders.h> // generated: the GLSL of src/gl/shaders/

#include "RendererParts.h"

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <sstream>

namespace terrain::gl {

namespace {

constexpr float kSky[3] = {0.62f, 0.76f, 0.92f};

// The shaders are files of src/gl/shaders/, embedded as string literals of
// their exact text (shaders::kTerrainVert ...: NUL-terminated, as
// buildProgram takes them).
// terrain.vert, terrain.frag: the terrain. Shading comes from the tile's
// colours baked per sample at upload (Shading.h), one filtered fetch at the
// fragment's grid coordinates: an adaptive mesh's large triangles shade as
// the full grid's samples do, so simplifying moves only the geometry,
// within its error bound.
// full_screen.vert: a triangle over the whole viewport, from the vertex index alone.
// occupancy_cells.frag, occupancy_blocks.frag: the occupancy mask in two
// passes, so that no fragment loops long (an empty block would test all of
// its 256 pixels; llvmpipe runs fragments in SIMD groups, so the slowest sets
// the pace). Both count cells and blocks from the window's top-left corner,
// rows downwards.
// Pass 1: one fragment per 8x8 cell of the window: 1 when some pixel of the
// cell has depth > 0 (drawn; the clear leaves 0). A whole cell takes 16
// gathers of 2x2 depths (llvmpipe at 1280x1024: 1-2 ms for both passes,
// against 4-5 ms with a fetch per pixel and 4x4 cells).
// Pass 2: one fragment per block of uBlock / CELL cells a side. The mask's rows
// run bottom-up as GL's do: block (c, r) from the top is texel (c, rows - 1 - r).

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

// Whether a draw needs the decorated program: level or rank colours, or tile bounds.
bool decorates(const RenderOptions& options, const RenderOptions::Tints& tints) {
  auto tinted = [](int tint) { return tint >= 0; };
  return options.lodColours || options.tileBounds || options.tint >= 0 || tints.strips.size() > 1 ||
         std::any_of(tints.perTile.begin(), tints.perTile.end(), tinted) ||
         std::any_of(tints.cuts.begin(), tints.cuts.end(), [&](const auto& cuts) {
           return std::any_of(cuts.begin(), cuts.end(), [&](const auto& c) { return tinted(c.tint); });
         });
}

} // namespace

TerrainRenderer::TerrainRenderer(const Functions& gl, const TileStore& store, TileCache& cache, int width, int height)
    : gl_(gl), store_(store), cache_(cache), frame_(store.manifest()),
      selector_(TileTable::fromStore(store, 3 * sizeof(float), sizeof(std::uint32_t))),
      meshBuilder_(store.manifest(), selector_.table()), meshCounts_(store.grid()), width_(width), height_(height) {}

Result<std::unique_ptr<TerrainRenderer>> TerrainRenderer::create(const Functions& gl, const TileStore& store,
                                                                 TileCache& cache, int width, int height) {
  std::unique_ptr<TerrainRenderer> r(new TerrainRenderer(gl, store, cache, width, height));
  if (auto ok = r->init(); !ok) {
    return fail(ok.error());
  }
  return r;
}

// The terrain program: plain (the baked colour alone) or decorated (level
// and rank colours, tile bounds: TERRAIN_DECORATED). Two programs, because
// llvmpipe runs every fragment through both sides of a branch even on a
// uniform: the decorations cost a plain frame a sixth of its time.
Result<TerrainRenderer::TerrainProgram> TerrainRenderer::buildTerrainProgram(bool decorated) const {
  const Functions& g = gl_;
  std::string fragment(shaders::kTerrainFrag.data());
  if (decorated) {
    fragment.insert(fragment.find('\n') + 1, "#define TERRAIN_DECORATED 1\n"); // after #version
  }
  auto id = buildProgram(g, shaders::kTerrainVert.data(), fragment.c_str());
  if (!id) {
    return fail(id.error());
  }
  TerrainProgram p;
  p.id = *id;
  p.uMvp = g.GetUniformLocation(p.id, "uMvp");
  p.uLevel = g.GetUniformLocation(p.id, "uLevel");
  p.uFlags = g.GetUniformLocation(p.id, "uFlags");
  p.uTint = g.GetUniformLocation(p.id, "uTint");
  p.uStrips = g.GetUniformLocation(p.id, "uStrips");
  p.uStripCount = g.GetUniformLocation(p.id, "uStripCount");
  p.uGrid = g.GetUniformLocation(p.id, "uGrid");
  if (decorated) {
    g.UseProgram(p.id); // the palettes, once: a program keeps its uniforms
    g.Uniform3fv(g.GetUniformLocation(p.id, "uLevels"), GLsizei(kLevelColours.size()), kLevelColours[0].data());
    g.Uniform3fv(g.GetUniformLocation(p.id, "uRanks"), GLsizei(kRankColours.size()), kRankColours[0].data());
    g.UseProgram(0);
  }
  return p;
}

Result<void> TerrainRenderer::init() {
  consumer_ = cache_.addConsumer();
  lastStats_ = cache_.stats(consumer_);
  const Functions& g = gl_;
  g.GenFramebuffers(1, &fbo_);
  g.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
  g.GenRenderbuffers(1, &colour_);
  g.BindRenderbuffer(GL_RENDERBUFFER, colour_);
  g.RenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width_, height_);
  g.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour_);
  // Textures read texel by texel (no filtering, no depth comparison).
  auto texture = [&](std::uint32_t& id, GLenum format, int w, int h) {
    g.GenTextures(1, &id);
    g.BindTexture(GL_TEXTURE_2D, id);
    g.TexStorage2D(GL_TEXTURE_2D, 1, format, w, h);
    g.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    g.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    g.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_NONE);
    g.BindTexture(GL_TEXTURE_2D, 0);
  };
  // Depth is a texture so that the occupancy pass can read it.
  texture(depth_, GL_DEPTH_COMPONENT32F, width_, height_);
  g.FramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, depth_, 0);
  if (g.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    return fail("OpenGL: the " + std::to_string(width_) + "x" + std::to_string(height_) +
                " framebuffer (RGBA8 + float depth) is incomplete");
  }
  // The occupancy passes' targets: one R8 texel per 8x8 cell (a texture, read
  // by the second pass) and one per block, each at most the viewport's count.
  const int cellCols = (width_ + kCell - 1) / kCell, cellRows = (height_ + kCell - 1) / kCell;
  const int blockCols = (width_ + kMinBlock - 1) / kMinBlock, blockRows = (height_ + kMinBlock - 1) / kMinBlock;
  texture(cells_, GL_R8, cellCols, cellRows);
  g.GenFramebuffers(1, &cellFbo_);
  g.BindFramebuffer(GL_FRAMEBUFFER, cellFbo_);
  g.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, cells_, 0);
  const bool cellsComplete = g.CheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
  g.GenFramebuffers(1, &maskFbo_);
  g.BindFramebuffer(GL_FRAMEBUFFER, maskFbo_);
  g.GenRenderbuffers(1, &mask_);
  g.BindRenderbuffer(GL_RENDERBUFFER, mask_);
  g.RenderbufferStorage(GL_RENDERBUFFER, GL_R8, blockCols, blockRows);
  g.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, mask_);
  if (!cellsComplete || g.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    return fail("OpenGL: the " + std::to_string(cellCols) + "x" + std::to_string(cellRows) + " and " +
                std::to_string(blockCols) + "x" + std::to_string(blockRows) +
                " occupancy framebuffers (R8) are incomplete");
  }
  g.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
  g.GenVertexArrays(1, &emptyVao_);
  for (const bool decorated : {false, true}) {
    auto program = buildTerrainProgram(decorated);
    if (!program) {
      return fail(program.error());
    }
    programs_[decorated ? 1 : 0] = *program;
  }
  auto cellProgram = buildProgram(g, shaders::kFullScreenVert.data(), shaders::kOccupancyCellsFrag.data());
  if (!cellProgram) {
    return fail(cellProgram.error());
  }
  cellProgram_ = *cellProgram;
  auto blockProgram = buildProgram(g, shaders::kFullScreenVert.data(), shaders::kOccupancyBlocksFrag.data());
  if (!blockProgram) {
    return fail(blockProgram.error());
  }
  blockProgram_ = *blockProgram;
  uCellWindow_ = g.GetUniformLocation(cellProgram_, "uWindow");
  uBlockCells_ = g.GetUniformLocation(blockProgram_, "uCells");
  uBlockRows_ = g.GetUniformLocation(blockProgram_, "uRows");
  // Which way a cell's triangles (a, b, d) turn seen from above: east then
  // south is clockwise in a north-up frame. Measured at the centre sample,
  // where a geographic frame's tangent plane touches the surface (far from
  // it, x and y alone can turn the other way; the surface does not).
  const GeoFrame& f = frame_;
  const double cx = std::floor(0.5 * double(store_.grid().width - 1)),
               cy = std::floor(0.5 * double(store_.grid().height - 1));
  const auto a = f.toMetric(cx, cy, 0.0), b = f.toMetric(cx + 1.0, cy, 0.0), d = f.toMetric(cx + 1.0, cy + 1.0, 0.0);
  const double turn = (b[0] - a[0]) * (d[1] - a[1]) - (b[1] - a[1]) * (d[0] - a[0]);
  frontFace_ = turn < 0 ? GL_CW : GL_CCW;
  return {};
}

TerrainRenderer::~TerrainRenderer() {
  for (auto& [k, t] : gpu_) {
    gl_.DeleteVertexArrays(1, &t.vao);
    gl_.DeleteBuffers(1, &t.vbo);
    gl_.DeleteTextures(1, &t.shade);
  }
  for (auto& [k, shape] : shapes_) {
    gl_.DeleteBuffers(1, &shape.ibo);
  }
  if (!queries_.empty()) {
    gl_.DeleteQueries(GLsizei(queries_.size()), queries_.data());
  }
  for (const TerrainProgram& p : programs_) {
    gl_.DeleteProgram(p.id);
  }
  gl_.DeleteProgram(cellProgram_);
  gl_.DeleteProgram(blockProgram_);
  gl_.DeleteTextures(1, &cells_);
  gl_.DeleteFramebuffers(1, &cellFbo_);
  gl_.DeleteVertexArrays(1, &emptyVao_);
  gl_.DeleteRenderbuffers(1, &colour_);
  gl_.DeleteTextures(1, &depth_);
  gl_.DeleteFramebuffers(1, &fbo_);
  gl_.DeleteRenderbuffers(1, &mask_);
  gl_.DeleteFramebuffers(1, &maskFbo_);
}

std::vector<FetchRequest> TerrainRenderer::fetchFor(const std::vector<RenderTile>& tiles) const {
  std::vector<FetchRequest> fetch;
  std::unordered_map<std::uint64_t, bool> asked; // ancestors already on the list
  for (const RenderTile& t : tiles) {
    if (gpu_.count(t.key.code()) != 0) {
      continue;
    }
    fetch.push_back({t.key, t.screenError});
    // Ancestors up to the first resident one, coarsest first: one stands in
    // for many tiles, so it comes before any of them.
    for (TileKey k{t.key.level - 1, t.key.x / 2, t.key.y / 2}; k.level >= 0; k = {k.level - 1, k.x / 2, k.y / 2}) {
      if (gpu_.count(k.code()) != 0 || !asked.emplace(k.code(), true).second) {
        break;
      }
      fetch.push_back({k, 1e30 - k.level});
    }
  }
  std::stable_sort(fetch.begin(), fetch.end(),
                   [](const FetchRequest& a, const FetchRequest& b) { return a.priority > b.priority; });
  return fetch;
}

PrepareStats TerrainRenderer::prepare(const std::vector<RenderTile>& draw, const std::vector<FetchRequest>& fetch,
                                      const RenderOptions& options) {
  ++frameNumber_;
  PrepareStats stats;
  const auto t = std::chrono::steady_clock::now();
  policy_.setBudget(options.gpuBudgetBytes);
  for (const RenderTile& rt : draw) {
    policy_.touch(rt.key, frameNumber_);
  }
  std::vector<FetchRequest> toLoad;
  std::uint64_t uploaded = 0;
  for (const FetchRequest& f : fetch) {
    if (gpu_.count(f.key.code()) != 0) {
      continue;
    }
    // Its vertices, and the index buffer of its shape if it is the first of that shape.
    const int vx = store_.grid().validX(f.key), vy = store_.grid().validY(f.key);
    const std::uint64_t need =
        selector_.table().at(f.key).bytes + (shapes_.count(shapeKey(vx, vy)) != 0 ? 0 : indexBytes(vx, vy));
    if (stats.uploads > 0 && uploaded + need > options.uploadBytesPerFrame) {
      if (!cache_.resident(f.key)) {
        toLoad.push_back(f);
      }
      continue;
    }
    // Room first: evict what this frame does not draw; a tile that still
    // does not fit waits (its ancestor is drawn), so the budget holds.
    if (!makeRoom(need)) {
      continue;
    }
    if (auto tile = cache_.get(f.key, consumer_)) {
      upload(*tile);
      ++stats.uploads;
      uploaded += need;
    } else {
      toLoad.push_back(f);
    }
  }
  // Meshes built before a neighbour arrived get its samples for their edge
  // normals, within what is left of this frame's upload budget (the size of
  // a mesh does not change, so the GPU budget holds). Neighbours not in the
  // pool are asked for after everything else, so that a mesh's normals do
  // not depend on which tiles happened to be loaded before it.
  std::vector<FetchRequest> neighbours;
  std::unordered_map<std::uint64_t, bool> asked;
  for (const RenderTile& rt : draw) {
    const auto it = gpu_.find(rt.key.code());
    if (it == gpu_.end() || it->second.missing == 0) {
      continue;
    }
    bool arrived = false;
    for (int side = 0; side < 4; ++side) {
      if ((it->second.missing >> side & 1u) == 0) {
        continue;
      }
      const TileKey n = MeshBuilder::neighbourKey(rt.key, side);
      if (cache_.resident(n)) {
        arrived = true;
      } else if (asked.emplace(n.code(), true).second) {
        neighbours.push_back({n, -1.0});
      }
    }
    if (!arrived || (uploaded > 0 && uploaded + it->second.bytes > options.uploadBytesPerFrame)) {
      continue;
    }
    if (auto tile = cache_.peek(rt.key)) {
      uploaded += it->second.bytes;
      upload(*tile);
      ++stats.rebuilds;
    }
  }
  // Adaptive meshes for this frame's tolerances, within what is left of the
  // upload budget (an index buffer is a few KiB); a tile whose band is not
  // built yet is drawn with the finest one it has, or its full grid.
  for (const RenderTile& rt : draw) {
    const auto it = gpu_.find(rt.key.code());
    if (!options.adaptiveMeshes || it == gpu_.end() || !it->second.splitErrors) {
      continue;
    }
    const int band = rtin::bandFor(rt.tolerance);
    const auto& bands = it->second.bands;
    const bool held = std::any_of(bands.begin(), bands.end(), [&](const Band& b) { return b.band == band; });
    if (!held && uploaded > 0 && uploaded >= options.uploadBytesPerFrame) {
      continue;
    }
    const Band* b = meshBand(it->second, rt.key, band); // a held band is only marked as drawn
    if (b != nullptr && !held) {
      uploaded += b->bytes;
      ++stats.meshes;
    }
  }
  stats.neighboursPending = neighbours.size();
  toLoad.insert(toLoad.end(), neighbours.begin(), neighbours.end());
  cache_.request(consumer_, toLoad);
  for (const TileKey& k : policy_.overBudget(frameNumber_)) {
    release(k);
  }
  std::size_t pending = 0;
  for (const FetchRequest& f : fetch) {
    pending += gpu_.count(f.key.code()) == 0 ? 1 : 0;
  }
  stats.fetchPending = pending;
  stats.uploadMs = msSince(t);
  return stats;
}

void TerrainRenderer::clear(const ScreenRect& window) {
  const Functions& g = gl_;
  g.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
  g.Viewport(0, 0, width_, height_);
  g.Enable(GL_SCISSOR_TEST);
  g.Scissor(window.x0, height_ - window.y1, window.x1 - window.x0, window.y1 - window.y0);
  g.ClearColor(kSky[0], kSky[1], kSky[2], 1.0f);
  g.ClearDepth(0.0);
  g.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  g.Disable(GL_SCISSOR_TEST);
}

namespace {

// The tiles' drawing order, nearest first: the depth test then rejects
// hidden fragments before they are shaded. (Ties by key, so every subset of
// a set draws in the same relative order and the ranks' shares match the
// whole frame.)
std::vector<std::size_t> nearestFirst(const std::vector<RenderTile>& tiles) {
  std::vector<std::size_t> order(tiles.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    order[k] = k;
  }
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return tiles[a].distance != tiles[b].distance ? tiles[a].distance < tiles[b].distance
                                                  : tiles[a].key.code() < tiles[b].key.code();
  });
  return order;
}

// The occlusion query of the tile being drawn: it ends when the next begins
// (and after the last tile).
struct FillQuery {
  const Functions& g;
  bool on;
  bool open = false;
  void begin(std::uint32_t query) {
    end();
    if (on) {
      g.BeginQuery(GL_SAMPLES_PASSED, query);
      open = true;
    }
  }
  void end() {
    if (open) {
      g.EndQuery(GL_SAMPLES_PASSED);
      open = false;
    }
  }
};

} // namespace

void TerrainRenderer::beginDraw(const ScreenRect& window, const RenderOptions& options, bool decorated) {
  const Functions& g = gl_;
  g.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
  g.Viewport(0, 0, width_, height_);
  g.Enable(GL_SCISSOR_TEST);
  g.Scissor(window.x0, height_ - window.y1, window.x1 - window.x0, window.y1 - window.y0);
  g.ClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
  g.Enable(GL_DEPTH_TEST);
  g.DepthFunc(GL_GREATER);
  // Back faces (slopes turned away, the underside) are culled: the surface
  // seen from above winds as the store's rows and columns do in metres.
  g.Enable(GL_CULL_FACE);
  g.CullFace(GL_BACK);
  g.FrontFace(frontFace_);
  g.PolygonMode(GL_FRONT_AND_BACK, options.wireframe ? GL_LINE : GL_FILL);
  program_ = &programs_[decorated ? 1 : 0];
  g.UseProgram(program_->id);
  g.ActiveTexture(GL_TEXTURE0); // the tiles' colour textures (uShade, binding 0)
  g.Uniform1i(program_->uFlags, (options.lodColours ? 1 : 0) | (options.tileBounds ? 2 : 0));
  g.Uniform1i(program_->uTint, options.tint);
}

void TerrainRenderer::drawPart(const GpuTile& tile, const TileKey& key, const RenderTile& rt,
                               const RenderTile::Part& part, bool adaptive, DrawStats& stats) const {
  const Functions& g = gl_;
  const TileGrid& grid = store_.grid();
  auto drawTriangles = [&](GLsizei count, GLenum type) {
    const std::int64_t triangles = count / 3, first = part.first(triangles), last = part.last(triangles);
    const std::size_t indexSize = type == GL_UNSIGNED_SHORT ? 2 : 4;
    if (last > first) {
      // GL takes an offset into the bound index buffer as a pointer.
      g.DrawElements(
          GL_TRIANGLES, GLsizei(3 * (last - first)), type,
          reinterpret_cast<const void*>(std::size_t(3 * first) * indexSize)); // NOLINT(performance-no-int-to-ptr)
    }
    stats.triangles += last - first;
  };
  if (key == rt.key) {
    if (const Band* band = adaptive ? bestBand(tile, rt.tolerance) : nullptr) {
      g.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, band->ibo);
      drawTriangles(band->count, band->type);
      return;
    }
    g.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, tile.indices->ibo);
    if (part.whole()) {
      g.DrawElements(GL_TRIANGLES, tile.indices->count, tile.indices->type, nullptr);
      stats.triangles += selector_.table().at(key).triangles;
    } else {
      drawTriangles(tile.indices->count, tile.indices->type);
    }
    return;
  }
  g.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, tile.indices->ibo); // the ancestor's full grid
  // The ancestor's cells over the tile's area: a run of cells per row of
  // its grid (cells come row by row, two triangles each, before the skirt).
  // In leaf samples: the tile's span over the ancestor's cells, rounded out.
  const std::int64_t stepA = grid.step(key.level), span = std::int64_t{grid.tileSize} * grid.step(rt.key.level);
  const std::int64_t dx = grid.leafX(rt.key) - grid.leafX(key), dy = grid.leafY(rt.key) - grid.leafY(key);
  const int i0 = int(dx / stepA), rowsFrom = int(dy / stepA);
  const int i1 = std::min(int(TileGrid::ceilDiv(dx + span, stepA)), tile.validX - 1);
  const int rowsTo = std::min(int(TileGrid::ceilDiv(dy + span, stepA)), tile.validY - 1);
  // A part of the tile: its part of these rows.
  const int rows = std::max(rowsTo - rowsFrom, 0);
  const int j0 = rowsFrom + int(part.first(rows)), j1 = rowsFrom + int(part.last(rows));
  const std::size_t indexSize = tile.indices->type == GL_UNSIGNED_SHORT ? 2 : 4;
  for (int j = j0; j < j1 && i0 < i1; ++j) {
    const std::size_t first = 6 * (std::size_t(j) * std::size_t(tile.validX - 1) + std::size_t(i0));
    // GL takes an offset into the bound index buffer as a pointer.
    g.DrawElements(GL_TRIANGLES, 6 * (i1 - i0), tile.indices->type,
                   reinterpret_cast<const void*>(first * indexSize)); // NOLINT(performance-no-int-to-ptr)
    stats.triangles += 2 * (i1 - i0);
  }
}

void TerrainRenderer::endDraw(bool measureFill, DrawStats& stats) {
  const Functions& g = gl_;
  g.BindVertexArray(0);
  g.PolygonMode(GL_FRONT_AND_BACK, GL_FILL);
  g.Disable(GL_CULL_FACE); // left as found: a window's own drawing follows
  g.Disable(GL_SCISSOR_TEST);
  g.Finish();
  if (measureFill) {
    stats.fragments = 0;
    for (std::size_t i = 0; i < stats.tileFragments.size(); ++i) {
      GLuint64 passed = 0;
      g.GetQueryObjectui64v(queries_[i], GL_QUERY_RESULT, &passed); // ready: the draw has finished
      stats.tileFragments[i].second = std::uint32_t(std::min<GLuint64>(passed, 0xffffffffu));
      stats.fragments += std::int64_t(passed);
    }
  }
}

DrawStats TerrainRenderer::draw(const Camera& camera, const std::vector<RenderTile>& tiles, const ScreenRect& window,
                                const RenderOptions& options) {
  DrawStats stats;
  const auto t = std::chrono::steady_clock::now();
  const Functions& g = gl_;
  RenderOptions::Tints tints;
  if (options.tints) {
    tints = options.tints(tiles);
  }
  const int strips = std::min(int(tints.strips.size()) - 1, 8);
  beginDraw(window, options, decorates(options, tints));
  if (strips > 0) {
    g.Uniform1iv(program_->uStrips, strips + 1, tints.strips.data());
  }
  g.Uniform1i(program_->uStripCount, std::max(strips, 0));
  const glm::dmat4 viewProjection = camera.projection() * camera.view();
  const TileGrid& grid = store_.grid();
  const std::vector<std::size_t> order = nearestFirst(tiles);
  if (options.measureFill && queries_.size() < tiles.size()) {
    const std::size_t have = queries_.size();
    queries_.resize(tiles.size());
    g.GenQueries(GLsizei(tiles.size() - have), queries_.data() + have);
  }
  FillQuery measure{g, options.measureFill};
  for (const std::size_t index : order) {
    const RenderTile& rt = tiles[index];
    if (index < tints.perTile.size()) {
      g.Uniform1i(program_->uTint, tints.perTile[index]);
    }
    TileKey key;
    const GpuTile* tile = drawable(rt.key, key);
    if (tile == nullptr) {
      ++stats.missing;
      continue;
    }
    // In double: the translation to the tile's centre is exact here, and
    // only the small tile-relative offsets go through float.
    const glm::mat4 mvp = glm::mat4(viewProjection * glm::translate(glm::dmat4(1.0), tile->origin));
    g.UniformMatrix4fv(program_->uMvp, 1, GL_FALSE, glm::value_ptr(mvp));
    g.Uniform1i(program_->uLevel, key.level);
    g.Uniform3f(program_->uGrid, float(tile->validX), float(tile->validY), float(grid.tileSize));
    g.BindVertexArray(tile->vao);
    g.BindTexture(GL_TEXTURE_2D, tile->shade); // what the fragments shade with (unit 0)
    if (options.measureFill) {
      measure.begin(queries_[stats.tileFragments.size()]);
      stats.tileFragments.emplace_back(index, 0);
    }
    ++stats.tiles;
    stats.substitutions += key == rt.key ? 0 : 1;
    // A whole tile cut between tints: each run in its own.
    const bool cut = index < tints.cuts.size() && !tints.cuts[index].empty() && rt.part.whole() && tints.parts > 0;
    if (!cut) {
      drawPart(*tile, key, rt, rt.part, options.adaptiveMeshes, stats);
      continue;
    }
    int begin = 0;
    for (const RenderOptions::Tints::Cut& c : tints.cuts[index]) {
      const int end = std::clamp(c.end, begin, tints.parts);
      g.Uniform1i(program_->uTint, c.tint);
      drawPart(*tile, key, rt, RenderTile::Part{begin, end, tints.parts}, options.adaptiveMeshes, stats);
      begin = end;
    }
  }
  measure.end();
  endDraw(options.measureFill, stats);
  stats.drawMs = msSince(t);
  return stats;
}

FrameStats TerrainRenderer::render(const Camera& camera, const RenderOptions& options, Image* out) {
  FrameStats stats;
  auto t = std::chrono::steady_clock::now();
  // The rendering set must fit the GPU cache with room to spare: while a
  // drawn parent waits for its children, both are on the GPU. Three
  // quarters of the budget for the set leaves that room.
  SelectionOptions selection = options.selection;
  const std::uint64_t setBudget = options.gpuBudgetBytes / 4 * 3;
  if (selection.memoryBudget == 0 || selection.memoryBudget > setBudget) {
    selection.memoryBudget = setBudget;
  }
  if (!options.freezeSelection || !haveLastSet_) {
    lastSet_ = selector_.select(
        camera, selection, [&](const TileKey& k) { return gpu_.count(k.code()) != 0; },
        options.adaptiveMeshes ? &meshCounts_ : nullptr);
    haveLastSet_ = true;
  }
  const RenderingSet& set = lastSet_;
  stats.selectMs = msSince(t);

  const PrepareStats p = prepare(set.tiles, set.fetch, options);
  lastNeighboursPending_ = p.neighboursPending;
  stats.frame = static_cast<int>(frameNumber_);
  stats.uploadMs = p.uploadMs;
  stats.uploads = p.uploads;
  stats.rebuilds = p.rebuilds;
  stats.fetchPending = p.fetchPending;

  const ScreenRect full{0, 0, width_, height_};
  t = std::chrono::steady_clock::now();
  clear(full);
  stats.clearMs = msSince(t);
  const DrawStats d = draw(camera, set.tiles, full, options);
  stats.drawMs = d.drawMs;
  stats.tiles = d.tiles;
  stats.substitutions = d.substitutions;
  stats.missing = d.missing;

  t = std::chrono::steady_clock::now();
  if (out != nullptr) {
    *out = readBack(full, options.readDepth);
  }
  stats.readbackMs = msSince(t);

  stats.triangles = d.triangles;
  stats.tilesPerLevel = set.tilesPerLevel;
  stats.maxScreenError = set.maxScreenError;
  stats.setTriangles = set.triangles;
  for (const RenderTile& rt : set.tiles) {
    stats.sharePixels += static_cast<std::int64_t>(footprintWithin(rt, {0, 0, width_, height_}));
  }
  cacheCountsInto(stats);
  return stats;
}

void TerrainRenderer::cacheCountsInto(FrameStats& stats) {
  const CacheStats now = cache_.stats(consumer_);
  stats.hits.resize(now.hits.size());
  stats.misses.resize(now.misses.size());
  for (std::size_t l = 0; l < now.hits.size(); ++l) {
    stats.hits[l] = now.hits[l] - lastStats_.hits[l];
    stats.misses[l] = now.misses[l] - lastStats_.misses[l];
  }
  stats.bytesRead = now.bytesRead - lastStats_.bytesRead;
  lastStats_ = now;
  stats.gpuBytes = policy_.bytes();
  stats.ramBytes = cache_.residentBytes();
}

void TerrainRenderer::blitTo(std::uint32_t framebuffer, int w, int h) const {
  gl_.BindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
  gl_.BindFramebuffer(GL_DRAW_FRAMEBUFFER, framebuffer);
  gl_.BlitFramebuffer(0, 0, width_, height_, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_LINEAR);
  gl_.BindFramebuffer(GL_FRAMEBUFFER, framebuffer);
}

PrimeStats TerrainRenderer::prime(std::uint64_t budgetBytes, const RenderOptions& options) {
  PrimeStats stats;
  const auto t = std::chrono::steady_clock::now();
  const std::uint64_t budget = std::min(budgetBytes, options.gpuBudgetBytes / 4);
  std::vector<RenderTile> tiles;
  const TileTable& table = selector_.table();
  for (int level = 0; level < store_.grid().levels; ++level) {
    std::vector<RenderTile> more;
    std::uint64_t bytes = 0;
    for (int y = 0; y < store_.grid().tilesY(level); ++y) {
      for (int x = 0; x < store_.grid().tilesX(level); ++x) {
        const TileKey k{level, x, y};
        if (table.contains(k)) {
          RenderTile tile;
          tile.key = k;
          tile.triangles = table.at(k).triangles;
          more.push_back(tile);
          bytes += table.at(k).bytes;
        }
      }
    }
    if (stats.bytes + bytes > budget) {
      break;
    }
    tiles.insert(tiles.end(), more.begin(), more.end());
    stats.bytes += bytes;
    stats.levels = level + 1;
  }
  stats.tiles = static_cast<int>(tiles.size());
  // Every tile at once (no upload budget), coarsest first; the rounds end
  // when each is on the GPU with its neighbours' normals, or when nothing
  // more can arrive (a failed read).
  RenderOptions o = options;
  o.uploadBytesPerFrame = std::numeric_limits<std::uint64_t>::max();
  for (const RenderTile& rt : tiles) {
    policy_.pin(rt.key);
  }
  if (!tiles.empty()) {
    settle(cache_, 100, [&] {
      std::vector<FetchRequest> missing;
      for (const RenderTile& rt : tiles) {
        if (gpu_.count(rt.key.code()) == 0) {
          missing.push_back({rt.key, double(store_.grid().levels - rt.key.level)});
        }
      }
      const PrepareStats p = prepare(tiles, missing, o);
      return SettleStep{missing.empty() && p.rebuilds == 0 && p.neighboursPending == 0, p.uploads > 0 || p.rebuilds > 0,
                        missing.size() + p.neighboursPending};
    });
  }
  for (const RenderTile& rt : tiles) {
    stats.failed += gpu_.count(rt.key.code()) == 0 ? 1 : 0;
  }
  stats.ms = msSince(t);
  return stats;
}

FrameStats TerrainRenderer::renderComplete(const Camera& camera, const RenderOptions& options, Image* out,
                                           int maxFrames) {
  const CacheStats before = cache_.stats();
  const Settled settled = settle(cache_, maxFrames, [&] {
    const FrameStats s = render(camera, options, nullptr);
    return SettleStep{s.fetchPending == 0 && s.uploads == 0 && s.rebuilds == 0 && lastNeighboursPending_ == 0,
                      s.uploads > 0 || s.rebuilds > 0}; // not `wanting`: the selection refines as tiles arrive
  });
  FrameStats last = render(camera, options, out);
  last.fetchWaitMs = settled.waitedMs;
  incomplete_.clear();
  const bool lacking = last.fetchPending > 0 || last.missing > 0 || last.substitutions > 0;
  const CacheStats after = cache_.stats();
  // A failed read is the pool's error, not a budget's; failed tiles are never
  // read again, so after one the lacking tiles cannot be told apart: no blame.
  if (lacking && after.failures == 0) {
    incomplete_ =
        lackingBudget(last.fetchPending, last.substitutions, last.missing, options, after.evictions > before.evictions);
  }
  return last;
}

std::string TerrainRenderer::lackingBudget(std::size_t pending, int substituted, int missing,
                                           const RenderOptions& options, bool evicted) const {
  const std::uint64_t gpuBytes = policy_.bytes(), ramBytes = cache_.residentBytes();
  // The GPU cache is full when the wanted tiles' meshes (each estimated as
  // the largest of the finest level's) would not fit beside what it holds;
  // the RAM pool when it evicted tiles the frame still wanted, or is within
  // a tenth of its budget.
  const double mib = 1024.0 * 1024.0;
  const std::uint64_t gpuBudget = options.gpuBudgetBytes, ramBudget = cache_.options().budgetBytes;
  if (largestTileBytes_ == 0) { // once: the table does not change
    const TileGrid& grid = store_.grid();
    const int leaf = grid.leafLevel();
    for (int y = 0; y < grid.tilesY(leaf); ++y) {
      for (int x = 0; x < grid.tilesX(leaf); ++x) {
        const TileKey k{leaf, x, y};
        largestTileBytes_ = selector_.table().contains(k) ? std::max(largestTileBytes_, selector_.table().at(k).bytes)
                                                          : largestTileBytes_;
      }
    }
  }
  const std::uint64_t oneTile = largestTileBytes_;
  const bool gpuFull =
      gpuBytes + std::max<std::size_t>(pending, 1) * oneTile > gpuBudget || double(gpuBytes) >= 0.9 * double(gpuBudget);
  const bool ramFull = evicted || double(ramBytes) >= 0.9 * double(ramBudget);
  std::string text = std::to_string(pending) + " wanted tile(s) not on the GPU after waiting";
  if (substituted > 0 || missing > 0) {
    text +=
        " (" + std::to_string(substituted) + " drawn from coarser tiles, " + std::to_string(missing) + " not drawn)";
  }
  char budgets[160];
  std::snprintf(budgets, sizeof budgets,
                "; GPU cache %.1f of %.1f MiB, RAM pool %.1f of %.1f MiB%s: ", double(gpuBytes) / mib,
                double(gpuBudget) / mib, double(ramBytes) / mib, double(ramBudget) / mib,
                evicted ? " (it evicted wanted tiles)" : "");
  text += budgets;
  text += gpuFull && ramFull ? "raise render.gpu_budget and render.ram_budget (--gpu-budget, --ram-budget)"
          : gpuFull          ? "raise render.gpu_budget (--gpu-budget)"
          : ramFull          ? "raise render.ram_budget (--ram-budget)"
                             : "the budgets cannot hold this frame's tiles (raise --gpu-budget, --ram-budget)";
  return text;
}

} // namespace terrain::gl
