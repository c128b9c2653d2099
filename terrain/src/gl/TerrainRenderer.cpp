#include <terrain/gl/TerrainRenderer.h>

#include <terrain/Rtin.h>
#include <terrain/gl/Shaders.h> // generated: the GLSL of src/gl/shaders/

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <limits>
#include <sstream>

namespace terrain::gl {

namespace {

std::uint64_t shapeKey(int vx, int vy) { return std::uint64_t(std::uint32_t(vx)) << 32 | std::uint32_t(vy); }

// Bytes of the shared index buffer of a vx x vy tile (16-bit indices when its vertices allow).
std::uint64_t indexBytes(int vx, int vy) {
  const std::uint64_t vertices = std::uint64_t(vx) * vy + 2ull * (vx + vy - 2);
  const std::uint64_t indices = 6ull * (vx - 1) * (vy - 1) + 12ull * 2 * (vx + vy - 2);
  return indices * (vertices <= 0xFFFFu ? 2 : 4);
}

constexpr float kSky[3] = {0.62f, 0.76f, 0.92f};

// The shaders are files of src/gl/shaders/, embedded as string literals of
// their exact text (shaders::kTerrainVert ...: NUL-terminated, as
// buildProgram takes them).
// terrain.vert, terrain.frag: the terrain. Shading comes from the tile's own
// vertices (its vertex buffer, read as a shader storage buffer), interpolated
// on the full grid's NW-SE triangles at the fragment's grid coordinates: an
// adaptive mesh's large triangles shade exactly as the full grid's cells
// would, so simplifying moves only the geometry, within its error bound.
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

} // namespace

TerrainRenderer::TerrainRenderer(const Functions& gl, const TileStore& store, TileCache& cache, int width, int height)
    : gl_(gl), store_(store), cache_(cache), frame_(store.manifest()),
      selector_(TileTable::fromStore(store, sizeof(MeshBuilder::Vertex))),
      meshBuilder_(store.manifest(), selector_.table()), meshCounts_(store.grid()), width_(width), height_(height) {}

Result<std::unique_ptr<TerrainRenderer>> TerrainRenderer::create(const Functions& gl, const TileStore& store,
                                                                 TileCache& cache, int width, int height) {
  std::unique_ptr<TerrainRenderer> r(new TerrainRenderer(gl, store, cache, width, height));
  if (auto ok = r->init(); !ok) {
    return fail(ok.error());
  }
  return r;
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
  auto program = buildProgram(g, shaders::kTerrainVert.data(), shaders::kTerrainFrag.data());
  if (!program) {
    return fail(program.error());
  }
  program_ = *program;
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
  uMvp_ = g.GetUniformLocation(program_, "uMvp");
  uLevel_ = g.GetUniformLocation(program_, "uLevel");
  uMinH_ = g.GetUniformLocation(program_, "uMinH");
  uMaxH_ = g.GetUniformLocation(program_, "uMaxH");
  uFlags_ = g.GetUniformLocation(program_, "uFlags");
  uTint_ = g.GetUniformLocation(program_, "uTint");
  uStrips_ = g.GetUniformLocation(program_, "uStrips");
  uStripCount_ = g.GetUniformLocation(program_, "uStripCount");
  uSun_ = g.GetUniformLocation(program_, "uSun");
  uGrid_ = g.GetUniformLocation(program_, "uGrid");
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
  }
  for (auto& [k, shape] : shapes_) {
    gl_.DeleteBuffers(1, &shape.ibo);
  }
  if (!queries_.empty()) {
    gl_.DeleteQueries(GLsizei(queries_.size()), queries_.data());
  }
  gl_.DeleteProgram(program_);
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

MeshBuilder::Neighbours TerrainRenderer::residentNeighbours(const TileKey& key) const {
  MeshBuilder::Neighbours n;
  std::shared_ptr<const Tile>* sides[4] = {&n.west, &n.east, &n.north, &n.south};
  for (int side = 0; side < 4; ++side) {
    const TileKey k = MeshBuilder::neighbourKey(key, side);
    if (selector_.table().contains(k)) {
      *sides[side] = cache_.peek(k);
    }
  }
  return n;
}

const TerrainRenderer::SharedIndices& TerrainRenderer::indicesFor(int vx, int vy) {
  const std::uint64_t key = shapeKey(vx, vy);
  if (auto it = shapes_.find(key); it != shapes_.end()) {
    return it->second;
  }
  const std::vector<std::uint32_t> indices = MeshBuilder::indices(vx, vy);
  const std::uint64_t vertices = std::uint64_t(vx) * vy + 2ull * (vx + vy - 2);
  SharedIndices shape;
  shape.count = static_cast<std::int32_t>(indices.size());
  const Functions& g = gl_;
  g.GenBuffers(1, &shape.ibo);
  // Filled through GL_ARRAY_BUFFER: the element binding belongs to a vertex array.
  g.BindBuffer(GL_ARRAY_BUFFER, shape.ibo);
  std::uint64_t bytes = 0;
  if (vertices <= 0xFFFFu) {
    const std::vector<std::uint16_t> narrow(indices.begin(), indices.end());
    shape.type = GL_UNSIGNED_SHORT;
    bytes = narrow.size() * sizeof(std::uint16_t);
    g.BufferData(GL_ARRAY_BUFFER, GLsizeiptr(bytes), narrow.data(), GL_STATIC_DRAW);
  } else {
    shape.type = GL_UNSIGNED_INT;
    bytes = indices.size() * sizeof(std::uint32_t);
    g.BufferData(GL_ARRAY_BUFFER, GLsizeiptr(bytes), indices.data(), GL_STATIC_DRAW);
  }
  g.BindBuffer(GL_ARRAY_BUFFER, 0);
  policy_.chargeShared(bytes); // shared, kept for the renderer's life
  return shapes_.emplace(key, shape).first->second;
}

void TerrainRenderer::release(const TileKey& key) {
  if (auto it = gpu_.find(key.code()); it != gpu_.end()) {
    gl_.DeleteVertexArrays(1, &it->second.vao);
    gl_.DeleteBuffers(1, &it->second.vbo);
    for (const Band& b : it->second.bands) {
      gl_.DeleteBuffers(1, &b.ibo);
    }
    gpu_.erase(it);
  }
  policy_.erase(key);
}

bool TerrainRenderer::makeRoom(std::uint64_t need) {
  const auto victims = policy_.roomFor(need, frameNumber_);
  if (!victims) {
    return false;
  }
  for (const TileKey& k : *victims) {
    release(k);
  }
  return true;
}

void TerrainRenderer::upload(const Tile& tile) {
  using Vertex = MeshBuilder::Vertex;
  const MeshBuilder::Mesh m = meshBuilder_.build(tile, residentNeighbours(tile.key));
  const Functions& g = gl_;
  release(tile.key); // a rebuild replaces the old mesh
  GpuTile t;
  t.missing = m.missing;
  t.indices = &indicesFor(tile.validX, tile.validY);
  t.validX = tile.validX;
  t.validY = tile.validY;
  g.GenVertexArrays(1, &t.vao);
  g.BindVertexArray(t.vao);
  g.GenBuffers(1, &t.vbo);
  g.BindBuffer(GL_ARRAY_BUFFER, t.vbo);
  g.BufferData(GL_ARRAY_BUFFER, GLsizeiptr(m.vertices.size() * sizeof(Vertex)), m.vertices.data(), GL_STATIC_DRAW);
  g.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, t.indices->ibo); // recorded in the vertex array
  // Separate attribute formats (GL 4.3): offsets are integers, not pointers.
  g.BindVertexBuffer(0, t.vbo, 0, sizeof(Vertex));
  g.VertexAttribFormat(0, 3, GL_FLOAT, GL_FALSE, offsetof(Vertex, x));
  g.VertexAttribFormat(1, 4, GL_INT_2_10_10_10_REV, GL_TRUE, offsetof(Vertex, normal));
  g.VertexAttribFormat(2, 1, GL_FLOAT, GL_FALSE, offsetof(Vertex, height));
  for (GLuint a = 0; a < 3; ++a) {
    g.VertexAttribBinding(a, 0);
    g.EnableVertexAttribArray(a);
  }
  g.BindVertexArray(0);
  t.origin = m.origin;
  t.bytes = m.vertices.size() * sizeof(Vertex);
  t.splitErrors = tile.splitErrors;
  if (!meshCounts_.countedHere(tile.key)) {
    // A tile without split errors (an edge tile, or none computed) draws its full grid in every band.
    const std::int64_t full = selector_.table().at(tile.key).triangles;
    rtin::BandTriangles counts{};
    counts.fill(std::uint32_t(full));
    meshCounts_.record(tile.key, full,
                       t.splitErrors ? rtin::trianglesPerBand(*t.splitErrors, store_.grid().tileSize + 1) : counts);
  }
  policy_.insert(tile.key, t.bytes, frameNumber_);
  gpu_[tile.key.code()] = t;
}

std::uint64_t TerrainRenderer::tileBytes(const GpuTile& tile) const {
  std::uint64_t bytes = tile.bytes;
  for (const Band& b : tile.bands) {
    bytes += b.bytes;
  }
  return bytes;
}

const TerrainRenderer::Band* TerrainRenderer::bestBand(const GpuTile& tile, double tolerance) {
  const Band* best = nullptr;
  for (const Band& b : tile.bands) {
    if (rtin::bandTolerance(b.band) <= tolerance && (best == nullptr || b.band > best->band)) {
      best = &b;
    }
  }
  return best;
}

const TerrainRenderer::Band* TerrainRenderer::meshBand(GpuTile& tile, const TileKey& key, int band) {
  for (Band& b : tile.bands) {
    if (b.band == band) {
      b.lastUsed = frameNumber_;
      return &b;
    }
  }
  const int size = store_.grid().tileSize + 1;
  const rtin::Mesh mesh = rtin::extract(*tile.splitErrors, size, rtin::bandTolerance(band));
  // The triangles, then the skirt along the mesh's border edges, hanging to
  // the lowered ring after the grid, as the full grid's.
  const std::vector<std::uint32_t> ring = MeshBuilder::borderRing(size, size);
  std::vector<std::uint32_t> lowered(std::size_t(size) * std::size_t(size), 0);
  const auto base = std::uint32_t(size) * std::uint32_t(size);
  for (std::size_t k = 0; k < ring.size(); ++k) {
    lowered[ring[k]] = base + std::uint32_t(k);
  }
  std::vector<std::uint32_t> indices(mesh.triangles.begin(), mesh.triangles.end());
  indices.reserve(indices.size() + 6 * mesh.border.size());
  for (std::size_t k = 0; k < mesh.border.size(); k += 2) {
    MeshBuilder::appendSkirt(indices, mesh.border[k], mesh.border[k + 1], lowered[mesh.border[k]],
                             lowered[mesh.border[k + 1]]);
  }
  // 16-bit indices where the tile's vertices allow (64-cell tiles), else 32-bit (256-cell tiles: 67,073 vertices).
  const bool narrow = base + ring.size() <= 0xFFFFu;
  const std::vector<std::uint16_t> shorts =
      narrow ? std::vector<std::uint16_t>(indices.begin(), indices.end()) : std::vector<std::uint16_t>{};
  Band b;
  b.band = band;
  b.count = static_cast<std::int32_t>(indices.size());
  b.type = narrow ? GL_UNSIGNED_SHORT : GL_UNSIGNED_INT;
  b.bytes = indices.size() * (narrow ? sizeof(std::uint16_t) : sizeof(std::uint32_t));
  b.lastUsed = frameNumber_;
  if (!makeRoom(b.bytes)) {
    return nullptr;
  }
  if (tile.bands.size() >= std::size_t(kMeshBands)) { // the least recently drawn band goes
    auto oldest = std::min_element(tile.bands.begin(), tile.bands.end(),
                                   [](const Band& x, const Band& y) { return x.lastUsed < y.lastUsed; });
    gl_.DeleteBuffers(1, &oldest->ibo);
    tile.bands.erase(oldest);
  }
  gl_.GenBuffers(1, &b.ibo);
  gl_.BindBuffer(GL_ARRAY_BUFFER, b.ibo); // filled through GL_ARRAY_BUFFER, as the shared indices
  gl_.BufferData(GL_ARRAY_BUFFER, GLsizeiptr(b.bytes),
                 narrow ? static_cast<const void*>(shorts.data()) : indices.data(), GL_STATIC_DRAW);
  gl_.BindBuffer(GL_ARRAY_BUFFER, 0);
  tile.bands.push_back(b);
  policy_.insert(key, tileBytes(tile), frameNumber_);
  return &tile.bands.back();
}

const TerrainRenderer::GpuTile* TerrainRenderer::drawable(const TileKey& key, TileKey& found) const {
  for (TileKey k = key; k.level >= 0; k = TileKey{k.level - 1, k.x / 2, k.y / 2}) {
    if (auto it = gpu_.find(k.code()); it != gpu_.end()) {
      found = k;
      return &it->second;
    }
  }
  return nullptr;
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

void TerrainRenderer::beginDraw(const ScreenRect& window, const RenderOptions& options) {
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
  g.UseProgram(program_);
  const auto& m = store_.manifest();
  g.Uniform1f(uMinH_, m.levelStats.empty() ? 0.0f : m.levelStats.front().minHeight);
  g.Uniform1f(uMaxH_, m.levelStats.empty() ? 1.0f : m.levelStats.front().maxHeight);
  g.Uniform1i(uFlags_, (options.lodColours ? 1 : 0) | (options.tileBounds ? 2 : 0));
  g.Uniform1i(uTint_, options.tint);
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
  beginDraw(window, options);
  RenderOptions::Tints tints;
  if (options.tints) {
    tints = options.tints(tiles);
  }
  const int strips = std::min(int(tints.strips.size()) - 1, 8);
  if (strips > 0) {
    g.Uniform1iv(uStrips_, strips + 1, tints.strips.data());
  }
  g.Uniform1i(uStripCount_, std::max(strips, 0));
  g.Uniform3f(uSun_, -0.5f, 0.6f, 0.62f); // from the north-west, 38 degrees up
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
      g.Uniform1i(uTint_, tints.perTile[index]);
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
    g.UniformMatrix4fv(uMvp_, 1, GL_FALSE, glm::value_ptr(mvp));
    g.Uniform1i(uLevel_, key.level);
    g.Uniform3f(uGrid_, float(tile->validX), float(tile->validY), float(grid.tileSize));
    g.BindVertexArray(tile->vao);
    g.BindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, tile->vbo); // what the fragments shade with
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
      g.Uniform1i(uTint_, c.tint);
      drawPart(*tile, key, rt, RenderTile::Part{begin, end, tints.parts}, options.adaptiveMeshes, stats);
      begin = end;
    }
  }
  measure.end();
  endDraw(options.measureFill, stats);
  stats.drawMs = msSince(t);
  return stats;
}

Image TerrainRenderer::readBack(const ScreenRect& rect, bool depth) const {
  Image out;
  const ScreenRect r{std::clamp(rect.x0, 0, width_), std::clamp(rect.y0, 0, height_), std::clamp(rect.x1, 0, width_),
                     std::clamp(rect.y1, 0, height_)};
  if (r.empty()) {
    return out;
  }
  out.width = r.x1 - r.x0;
  out.height = r.y1 - r.y0;
  const Functions& g = gl_;
  g.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
  g.PixelStorei(GL_PACK_ALIGNMENT, 1);
  g.ReadBuffer(GL_COLOR_ATTACHMENT0);
  // GL's rows run bottom-up: read, then flip into top-row-first order.
  const int glY = height_ - r.y1;
  std::vector<std::uint8_t> rows(out.pixels() * 4);
  g.ReadPixels(r.x0, glY, out.width, out.height, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
  out.rgba.resize(rows.size());
  const std::size_t stride = std::size_t(out.width) * 4;
  for (int j = 0; j < out.height; ++j) {
    std::copy_n(rows.data() + std::size_t(out.height - 1 - j) * stride, stride,
                out.rgba.data() + std::size_t(j) * stride);
  }
  if (depth) {
    std::vector<float> d(out.pixels());
    g.ReadPixels(r.x0, glY, out.width, out.height, GL_DEPTH_COMPONENT, GL_FLOAT, d.data());
    out.depth.resize(d.size());
    const auto w = std::size_t(out.width);
    for (int j = 0; j < out.height; ++j) {
      std::copy_n(d.data() + std::size_t(out.height - 1 - j) * w, w, out.depth.data() + std::size_t(j) * w);
    }
  }
  return out;
}

std::vector<std::uint8_t> TerrainRenderer::occupancy(const ScreenRect& rect, int block) const {
  const ScreenRect r{std::clamp(rect.x0, 0, width_), std::clamp(rect.y0, 0, height_), std::clamp(rect.x1, 0, width_),
                     std::clamp(rect.y1, 0, height_)};
  block = (std::max(block, kMinBlock) + kCell - 1) / kCell * kCell;
  if (r.empty()) {
    return {};
  }
  const int cols = (r.x1 - r.x0 + block - 1) / block, rows = (r.y1 - r.y0 + block - 1) / block;
  const int cellCols = (r.x1 - r.x0 + kCell - 1) / kCell, cellRows = (r.y1 - r.y0 + kCell - 1) / kCell;
  const Functions& g = gl_;
  g.Disable(GL_DEPTH_TEST);
  g.Disable(GL_SCISSOR_TEST);
  g.BindVertexArray(emptyVao_);
  g.ActiveTexture(GL_TEXTURE0);
  g.BindFramebuffer(GL_FRAMEBUFFER, cellFbo_);
  g.Viewport(0, 0, cellCols, cellRows);
  g.UseProgram(cellProgram_);
  g.BindTexture(GL_TEXTURE_2D, depth_);
  g.Uniform4i(uCellWindow_, r.x0, height_ - r.y1, r.x1, height_ - r.y0);
  g.DrawArrays(GL_TRIANGLES, 0, 3);
  g.BindFramebuffer(GL_FRAMEBUFFER, maskFbo_);
  g.Viewport(0, 0, cols, rows);
  g.UseProgram(blockProgram_);
  g.BindTexture(GL_TEXTURE_2D, cells_);
  g.Uniform3i(uBlockCells_, cellCols, cellRows, block / kCell);
  g.Uniform1i(uBlockRows_, rows);
  g.DrawArrays(GL_TRIANGLES, 0, 3);
  g.BindVertexArray(0);
  g.BindTexture(GL_TEXTURE_2D, 0);
  std::vector<std::uint8_t> rowsUp(std::size_t(cols) * std::size_t(rows));
  g.PixelStorei(GL_PACK_ALIGNMENT, 1);
  g.ReadBuffer(GL_COLOR_ATTACHMENT0);
  g.ReadPixels(0, 0, cols, rows, GL_RED, GL_UNSIGNED_BYTE, rowsUp.data());
  g.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
  std::vector<std::uint8_t> mask(rowsUp.size());
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i) {
      mask[std::size_t(j) * std::size_t(cols) + std::size_t(i)] =
          rowsUp[std::size_t(rows - 1 - j) * std::size_t(cols) + std::size_t(i)] != 0 ? 1 : 0;
    }
  }
  return mask;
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
  const Settled settled = settle(cache_, maxFrames, [&] {
    const FrameStats s = render(camera, options, nullptr);
    return SettleStep{s.fetchPending == 0 && s.uploads == 0 && s.rebuilds == 0 && lastNeighboursPending_ == 0,
                      s.uploads > 0 || s.rebuilds > 0}; // not `wanting`: the selection refines as tiles arrive
  });
  FrameStats last = render(camera, options, out);
  last.fetchWaitMs = settled.waitedMs;
  return last;
}

} // namespace terrain::gl
