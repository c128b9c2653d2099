#include <datatools/MeshExport.h>

#include <terrain/GeoFrame.h>
#include <terrain/LodSelector.h>
#include <terrain/MeshBuilder.h>
#include <terrain/Process.h>
#include <terrain/Rtin.h>

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <unistd.h>
#include <unordered_map>
#include <vector>

namespace datatools {
namespace {

using terrain::fail;
using terrain::Result;
using terrain::TileKey;

// Leaf-sample rectangle [c0, c1] x [r0, r1].
struct SampleRect {
  double c0 = 0, r0 = 0, c1 = 0, r1 = 0;
  bool meets(double a0, double b0, double a1, double b1) const { return a0 <= c1 && a1 >= c0 && b0 <= r1 && b1 >= r0; }
};

// The bounds as leaf samples (the source axes are linear in them), clipped to the store.
Result<SampleRect> sampleRect(const terrain::TileStore& store, const MeshExportOptions& options) {
  const auto& m = store.manifest();
  SampleRect all{0, 0, double(m.width - 1), double(m.height - 1)};
  if (!options.bounds) {
    return all;
  }
  const auto& b = *options.bounds;
  if (!(b[0] < b[2] && b[1] < b[3])) {
    return fail("--bounds: west < east and south < north expected, got " + std::to_string(b[0]) + ", " +
                std::to_string(b[1]) + ", " + std::to_string(b[2]) + ", " + std::to_string(b[3]));
  }
  const terrain::GeoFrame frame(m);
  const auto o = frame.sourceXY(0, 0), e = frame.sourceXY(1, 0), s = frame.sourceXY(0, 1);
  const double ca = (b[0] - o[0]) / (e[0] - o[0]), cb = (b[2] - o[0]) / (e[0] - o[0]);
  const double ra = (b[1] - o[1]) / (s[1] - o[1]), rb = (b[3] - o[1]) / (s[1] - o[1]);
  SampleRect r{std::max(std::min(ca, cb), 0.0), std::max(std::min(ra, rb), 0.0), std::min(std::max(ca, cb), all.c1),
               std::min(std::max(ra, rb), all.r1)};
  if (!(r.c0 <= r.c1 && r.r0 <= r.r1)) {
    return fail("--bounds " + std::to_string(b[0]) + ", " + std::to_string(b[1]) + ", " + std::to_string(b[2]) + ", " +
                std::to_string(b[3]) + " lie outside the store (its bounds: " + std::to_string(m.sourceBounds[0]) +
                ", " + std::to_string(m.sourceBounds[1]) + ", " + std::to_string(m.sourceBounds[2]) + ", " +
                std::to_string(m.sourceBounds[3]) + ")");
  }
  return r;
}

// What a flat triangle within a tile of this level can miss of the curved
// Earth in a tangent-plane frame: a triangle of the tile lies in a circle of
// radius side/sqrt(2), and a chord plane that close misses the sphere by at
// most r^2 / (2R). Zero for planar frames.
double curvatureBound(const terrain::TileStore& store, int level) {
  const auto& m = store.manifest();
  if (m.frame != terrain::FrameKind::Geographic) {
    return 0;
  }
  const auto& g = store.grid();
  // The spacing at the centre, and 5 % for how it varies over a store (east-west, with the latitude).
  const auto spacing = terrain::GeoFrame(m).sampleSpacing(0.5 * (m.width - 1), 0.5 * (m.height - 1));
  const double side = double(g.tileSize) * double(g.step(level)) * std::max(spacing[0], spacing[1]) * 1.05;
  return side * side / 2.0 / (2.0 * kCurvatureRadius);
}

struct Gathered {
  std::vector<float> positions, normals;
  std::vector<std::uint32_t> indices;
  std::array<double, 3> lo{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                           std::numeric_limits<double>::max()};
  std::array<double, 3> hi{-std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(),
                           -std::numeric_limits<double>::max()};
  MeshExportReport report;
};

// Tile `key`'s triangles within the bounds, meshed within `tolerance` metres
// (negative: its full grid), appended to `out`.
Result<void> emitTile(const terrain::TileStore& store, terrain::RecentTiles& tiles, const terrain::MeshBuilder& builder,
                      const TileKey& key, double tolerance, const SampleRect& rect, Gathered& out) {
  auto read = tiles.get(key);
  if (!read) {
    return fail(read.error());
  }
  const std::shared_ptr<const terrain::Tile> tile = *read; // kept while its neighbours are read
  terrain::MeshBuilder::Neighbours around;
  for (int side = 0; side < 4; ++side) {
    const TileKey n = terrain::MeshBuilder::neighbourKey(key, side);
    if (store.find(n) != nullptr) {
      auto t = tiles.get(n);
      if (!t) {
        return fail(t.error());
      }
      (side == 0 ? around.west : side == 1 ? around.east : side == 2 ? around.north : around.south) = *t;
    }
  }
  const terrain::MeshBuilder::Mesh mesh = builder.build(*tile, around);
  const int vx = tile->validX, vy = tile->validY, size = tile->size;
  std::vector<std::uint32_t> triangles;
  if (tolerance >= 0 && terrain::rtin::fits(size, vx, vy)) {
    const auto errors = terrain::rtin::splitErrors(tile->raw.data(), size, store.manifest().heightScale);
    triangles = terrain::rtin::extract(errors, size, tolerance).triangles; // grid indices: size == vx
  } else {
    const auto all = terrain::MeshBuilder::indices(vx, vy);
    const auto grid = static_cast<std::uint32_t>(vx * vy);
    for (std::size_t t = 0; t + 2 < all.size(); t += 3) {
      if (all[t] < grid && all[t + 1] < grid && all[t + 2] < grid) { // not the skirts
        triangles.insert(triangles.end(), all.begin() + std::ptrdiff_t(t), all.begin() + std::ptrdiff_t(t + 3));
      }
    }
  }
  const auto& g = store.grid();
  const double step = double(g.step(key.level));
  const double col0 = double(key.x) * g.tileSize * step, row0 = double(key.y) * g.tileSize * step;
  std::unordered_map<std::uint32_t, std::uint32_t> used;
  std::int64_t kept = 0;
  for (std::size_t t = 0; t + 2 < triangles.size(); t += 3) {
    double c0 = 1e300, c1 = -1e300, r0 = 1e300, r1 = -1e300;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = triangles[t + std::size_t(k)];
      const std::uint32_t i = v % std::uint32_t(vx), j = v / std::uint32_t(vx); // the vertex's grid column, row
      const double c = col0 + double(i) * step, r = row0 + double(j) * step;
      c0 = std::min(c0, c), c1 = std::max(c1, c), r0 = std::min(r0, r), r1 = std::max(r1, r);
    }
    if (!rect.meets(c0, r0, c1, r1)) {
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = triangles[t + std::size_t(k)];
      auto [it, fresh] = used.emplace(v, static_cast<std::uint32_t>(out.positions.size() / 3));
      if (fresh) {
        const auto& vertex = mesh.vertices[v];
        const std::array<double, 3> p{mesh.origin.x + vertex.x, mesh.origin.y + vertex.y, mesh.origin.z + vertex.z};
        const glm::vec3 n = glm::normalize(terrain::MeshBuilder::unpackNormal(vertex.normal));
        for (int a = 0; a < 3; ++a) {
          out.positions.push_back(static_cast<float>(p[std::size_t(a)]));
          out.lo[std::size_t(a)] = std::min(out.lo[std::size_t(a)], double(out.positions.back()));
          out.hi[std::size_t(a)] = std::max(out.hi[std::size_t(a)], double(out.positions.back()));
        }
        out.normals.insert(out.normals.end(), {n.x, n.y, n.z});
      }
      out.indices.push_back(it->second);
    }
    ++kept;
  }
  if (kept > 0) {
    ++out.report.tiles;
    out.report.triangles += kept;
    out.report.finestLevel = std::max(out.report.finestLevel, key.level);
  }
  return {};
}

// Appends `bytes` to the buffer as a view; its index.
int addView(tinygltf::Model& model, const void* data, std::size_t bytes, int target) {
  auto& buffer = model.buffers[0].data;
  while (buffer.size() % 4 != 0) {
    buffer.push_back(0);
  }
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buffer.size();
  view.byteLength = bytes;
  view.target = target;
  const auto* p = static_cast<const unsigned char*>(data);
  buffer.insert(buffer.end(), p, p + bytes);
  model.bufferViews.push_back(view);
  return int(model.bufferViews.size()) - 1;
}

int addAccessor(tinygltf::Model& model, int view, int componentType, std::size_t count, int type) {
  tinygltf::Accessor a;
  a.bufferView = view;
  a.componentType = componentType;
  a.count = count;
  a.type = type;
  model.accessors.push_back(a);
  return int(model.accessors.size()) - 1;
}

// JSON as glTF's extras hold it: arrays as arrays, numbers as numbers.
tinygltf::Value toValue(const nlohmann::json& j) {
  if (j.is_array()) {
    tinygltf::Value::Array a;
    for (const auto& item : j) {
      a.push_back(toValue(item));
    }
    return tinygltf::Value(std::move(a));
  }
  if (j.is_object()) {
    tinygltf::Value::Object o;
    for (const auto& [k, v] : j.items()) {
      o[k] = toValue(v);
    }
    return tinygltf::Value(std::move(o));
  }
  if (j.is_number()) {
    return tinygltf::Value(j.get<double>());
  }
  if (j.is_boolean()) {
    return tinygltf::Value(j.get<bool>());
  }
  return j.is_string() ? tinygltf::Value(j.get<std::string>()) : tinygltf::Value();
}

tinygltf::Value georeference(const terrain::TileStore& store, const MeshExportOptions& options) {
  const auto& m = store.manifest();
  nlohmann::json j;
  j["crs_wkt"] = m.crsWkt;
  j["frame"] = terrain::toString(m.frame);
  j["frame_origin"] = m.frameOrigin;
  j["geotransform"] = m.geoTransform;
  j["source_bounds"] = m.sourceBounds;
  j["axes"] = "positions in the store's metric frame: x east, y north, z up (metres); the root node turns z up "
              "into glTF's y up";
  j["error_metres"] = options.errorMetres;
  j["store"] = store.path();
  return toValue(j);
}

Result<void> writeGlb(const Gathered& g, const terrain::TileStore& store, const MeshExportOptions& options,
                      const std::string& path) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "parterra-tile " PARTERRA_VERSION;
  model.asset.extras = georeference(store, options);
  model.buffers.emplace_back();
  const int positions =
      addAccessor(model, addView(model, g.positions.data(), g.positions.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                  TINYGLTF_COMPONENT_TYPE_FLOAT, g.positions.size() / 3, TINYGLTF_TYPE_VEC3);
  model.accessors[std::size_t(positions)].minValues = {g.lo[0], g.lo[1], g.lo[2]};
  model.accessors[std::size_t(positions)].maxValues = {g.hi[0], g.hi[1], g.hi[2]};
  const int normals =
      addAccessor(model, addView(model, g.normals.data(), g.normals.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                  TINYGLTF_COMPONENT_TYPE_FLOAT, g.normals.size() / 3, TINYGLTF_TYPE_VEC3);
  const int indices =
      addAccessor(model, addView(model, g.indices.data(), g.indices.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                  TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, g.indices.size(), TINYGLTF_TYPE_SCALAR);
  tinygltf::Material material;
  material.name = "terrain";
  material.pbrMetallicRoughness.baseColorFactor = {0.45, 0.52, 0.36, 1.0};
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 1.0;
  model.materials.push_back(material);
  tinygltf::Primitive primitive;
  primitive.attributes["POSITION"] = positions;
  primitive.attributes["NORMAL"] = normals;
  primitive.indices = indices;
  primitive.material = 0;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  tinygltf::Mesh mesh;
  mesh.name = "terrain";
  mesh.primitives.push_back(primitive);
  model.meshes.push_back(mesh);
  tinygltf::Node node;
  node.name = std::filesystem::path(store.path()).filename().string();
  node.mesh = 0;
  node.matrix = {1, 0, 0, 0, 0, 0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1}; // z up to y up: (x, y, z) -> (x, z, -y)
  model.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes = {0};
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  terrain::PartialFile partial(path + ".partial-" + std::to_string(::getpid()) + ".glb");
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToFile(&model, partial.path(), false, true, false, true)) {
    return fail(path + ": write failed");
  }
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(partial.path(), ec);
  if (ec || bytes < 12 + g.positions.size() * 4) {
    return fail(path + ": write failed (" + (ec ? ec.message() : std::string("short file, disk full?")) + ")");
  }
  std::filesystem::rename(partial.path(), path, ec);
  if (ec) {
    return fail(path + ": cannot rename into place (" + ec.message() + ")");
  }
  partial.keep();
  return {};
}

} // namespace

Result<MeshExportReport> exportMesh(const terrain::TileStore& store, const std::string& path,
                                    const MeshExportOptions& options, const Progress& progress) {
  if (!(options.errorMetres > 0 && std::isfinite(options.errorMetres))) {
    return fail("--error " + std::to_string(options.errorMetres) + " is not a finite number of metres > 0");
  }
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !options.force) {
    return fail(path + ": already exists (use --force to replace it)");
  }
  const auto rect = sampleRect(store, options);
  if (!rect) {
    return fail(rect.error());
  }
  const auto& g = store.grid();
  const terrain::TileTable table = terrain::TileTable::fromStore(store);
  const terrain::MeshBuilder builder(store.manifest(), table);
  Gathered out;
  // The walk is depth first in Z order: a tile's neighbours were mostly read
  // just before it (64 tiles: a few rows of tiles at any level).
  terrain::RecentTiles tiles(store, 64);
  std::vector<TileKey> todo;
  for (int y = g.tilesY(0) - 1; y >= 0; --y) {
    for (int x = g.tilesX(0) - 1; x >= 0; --x) {
      todo.push_back({0, x, y});
    }
  }
  std::int64_t visited = 0;
  while (!todo.empty()) {
    const TileKey k = todo.back();
    todo.pop_back();
    const terrain::TileEntry* e = store.find(k);
    if (e == nullptr) {
      continue;
    }
    const double step = double(g.step(k.level));
    const double c0 = double(k.x) * g.tileSize * step, r0 = double(k.y) * g.tileSize * step;
    if (!rect->meets(c0, r0, c0 + g.tileSize * step, r0 + g.tileSize * step)) {
      continue;
    }
    const double slack = options.errorMetres - double(e->error) - curvatureBound(store, k.level);
    if (slack >= 0 || k.level == g.leafLevel()) {
      // The leaf level with no slack left for curvature: its full grid (cells too small to bend).
      if (auto r = emitTile(store, tiles, builder, k, slack >= 0 ? slack : -1.0, *rect, out); !r) {
        return fail(r.error());
      }
      if (progress && ++visited % 64 == 0) {
        progress(std::min(0.99, double(out.report.tiles) / double(store.entries().size())), "export-mesh");
      }
      continue;
    }
    for (int c = 3; c >= 0; --c) {
      todo.push_back(k.child(c));
    }
  }
  if (out.indices.empty()) {
    return fail(path + ": no triangle lies within the bounds");
  }
  out.report.vertices = static_cast<std::int64_t>(out.positions.size() / 3);
  out.report.tilesRead = static_cast<std::int64_t>(tiles.reads());
  if (auto r = writeGlb(out, store, options, path); !r) {
    return fail(r.error());
  }
  if (progress) {
    progress(1.0, "export-mesh");
  }
  return out.report;
}

} // namespace datatools
