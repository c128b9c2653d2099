#pragma once
// MeshBuilder: a tile's mesh as the renderer uploads it (no GL).
//
// A mesh is compact: 20 bytes a vertex (float position relative to the
// tile's centre, normal packed in 10-bit components, float height; the GPU
// gets the positions and a colour texel a sample baked from the rest,
// gl/Shading.h) and no indices of its own: every tile of the
// same shape (samples across and down) draws with one shared index list,
// indices(). Precision: the origin is in double, only the small offsets go
// through float.
//
// Normals are central differences of the heights everywhere the samples
// exist: across a border they use the neighbour's, so that both tiles of a
// shared edge shade it alike. Skirts, the border ring once more lowered,
// hide the cracks towards coarser neighbours.
//
// Immutable after construction; build() may be called from any thread.

#include <terrain/GeoFrame.h>
#include <terrain/LodSelector.h>
#include <terrain/StoreFormat.h>
#include <terrain/TileGrid.h>
#include <terrain/TileStore.h>

#include <glm/glm.hpp>

#include <cstdint>
#include <initializer_list>
#include <memory>
#include <vector>

namespace terrain {

class MeshBuilder {
public:
  // Tile-relative vertex positions of a tile as the renderer uploads them
  // (origin in double, offsets in float).
  struct Vertex {
    float x, y, z;        // position relative to the mesh origin, metres
    std::uint32_t normal; // GL_INT_2_10_10_10_REV, x in the low bits
    float height;         // metres above the datum, for the colour ramp
  };
  static_assert(sizeof(Vertex) == 20);
  struct Mesh {
    glm::dvec3 origin{0.0};
    std::vector<Vertex> vertices; // validX * validY grid vertices, row by row, then the skirt ring
    // Same-level neighbours that exist but whose samples were not at hand,
    // so normals on that edge are one-sided (bits: 1 west, 2 east, 4 north, 8 south).
    unsigned missing = 0;
  };
  // The tiles around one, at its level (any may be null).
  struct Neighbours {
    std::shared_ptr<const Tile> west, east, north, south;
  };

  // `manifest`: the store's grid, metric frame and height units; `table`:
  // which tiles exist (a missing neighbour) and their errors (the skirts'
  // depth), kept by reference: it must outlive the builder.
  MeshBuilder(const Manifest& manifest, const TileTable& table);
  MeshBuilder(const Manifest& manifest, TileTable&& table) = delete;

  Mesh build(const Tile& tile, const Neighbours& neighbours = {}) const;

  static TileKey neighbourKey(const TileKey& k, int side); // side 0..3: west, east, north, south
  // The triangles of every tile of vx x vy samples: cells split along NW-SE,
  // then the skirt joining the border ring to its lowered copy, its outer
  // face (appendSkirt).
  static std::vector<std::uint32_t> indices(int vx, int vy);
  // Indices of a tile's border vertices, once round (clockwise from the north-west corner).
  static std::vector<std::uint32_t> borderRing(int vx, int vy);
  // The skirt under one border edge (top0, top1, clockwise round the tile
  // seen from above) to its lowered copy (low0, low1): two triangles facing
  // out of the tile. A crack between two tiles shows only from the side of
  // the lower of their edges, through the higher edge's skirt, which faces
  // that side; a skirt's inner face is always behind its own tile's surface,
  // so it is not drawn (8 % of an adaptive frame's triangles on N49 Turn).
  template <typename Index>
  static void appendSkirt(std::vector<Index>& out, std::uint32_t top0, std::uint32_t top1, std::uint32_t low0,
                          std::uint32_t low1) {
    for (const std::uint32_t i : {top0, low0, top1, top1, low0, low1}) {
      out.push_back(static_cast<Index>(i));
    }
  }
  // A unit normal in 10-bit signed normalised components, and back (the GL rule).
  static std::uint32_t packNormal(const glm::dvec3& n);
  static glm::vec3 unpackNormal(std::uint32_t packed);

private:
  double toMetres(float raw) const { return raw * heightScale_ + heightOffset_; } // as TileStore::toMetres

  GeoFrame frame_;
  TileGrid grid_;
  double heightScale_, heightOffset_;
  const TileTable& table_;
};

} // namespace terrain
