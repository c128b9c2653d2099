// TerrainRenderer's GPU mesh and band cache: the tiles' vertex buffers, the
// shared full-grid index buffers, the adaptive meshes (bands) built on
// demand, and their eviction within the GPU budget (GpuCachePolicy).
#include <terrain/gl/TerrainRenderer.h>

#include <terrain/gl/Shading.h>

#include "RendererParts.h"

#include <algorithm>
#include <cstddef>
#include <limits>

namespace terrain::gl {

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
    gl_.DeleteTextures(1, &it->second.shade);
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
  const MeshBuilder::Mesh m = meshBuilder_.build(tile, residentNeighbours(tile.key));
  const Functions& g = gl_;
  release(tile.key); // a rebuild replaces the old mesh
  GpuTile t;
  t.missing = m.missing;
  t.indices = &indicesFor(tile.validX, tile.validY);
  t.validX = tile.validX;
  t.validY = tile.validY;
  // The GPU holds positions alone: the shading is the colour texture's.
  std::vector<float> positions(3 * m.vertices.size());
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    positions[3 * i] = m.vertices[i].x;
    positions[3 * i + 1] = m.vertices[i].y;
    positions[3 * i + 2] = m.vertices[i].z;
  }
  g.GenVertexArrays(1, &t.vao);
  g.BindVertexArray(t.vao);
  g.GenBuffers(1, &t.vbo);
  g.BindBuffer(GL_ARRAY_BUFFER, t.vbo);
  g.BufferData(GL_ARRAY_BUFFER, GLsizeiptr(positions.size() * sizeof(float)), positions.data(), GL_STATIC_DRAW);
  g.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, t.indices->ibo); // recorded in the vertex array
  // Separate attribute formats (GL 4.3): offsets are integers, not pointers.
  g.BindVertexBuffer(0, t.vbo, 0, 3 * sizeof(float));
  g.VertexAttribFormat(0, 3, GL_FLOAT, GL_FALSE, 0);
  g.VertexAttribBinding(0, 0);
  g.EnableVertexAttribArray(0);
  g.BindVertexArray(0);
  const auto& levels = store_.manifest().levelStats;
  const std::vector<std::uint32_t> colours =
      shadeSamples(m, tile.validX, tile.validY, levels.empty() ? 0.0f : levels.front().minHeight,
                   levels.empty() ? 1.0f : levels.front().maxHeight);
  g.GenTextures(1, &t.shade);
  g.BindTexture(GL_TEXTURE_2D, t.shade);
  g.TexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA8, tile.validX, tile.validY);
  g.PixelStorei(GL_UNPACK_ALIGNMENT, 4);
  g.TexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, tile.validX, tile.validY, GL_RGBA, GL_UNSIGNED_BYTE, colours.data());
  g.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  g.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  g.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  g.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  g.BindTexture(GL_TEXTURE_2D, 0);
  t.origin = m.origin;
  t.bytes = positions.size() * sizeof(float) + colours.size() * sizeof(std::uint32_t);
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
  indices.reserve(indices.size() + 3 * mesh.border.size());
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

} // namespace terrain::gl
