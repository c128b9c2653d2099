#pragma once
// The terrain within an error bound as one glTF 2.0 binary (.glb), for
// Blender, three.js or any glTF viewer.
//
// The tiles are the coarsest cut of the quadtree whose error, plus what a
// flat triangle loses to the Earth's curvature over a tile (a geographic
// store's frame is a local tangent plane), fits the bound; each is meshed
// adaptively (Rtin.h) within the slack the bound leaves it, or as its full
// grid when none is left. Positions are in the store's metric frame (x east,
// y north, z up; the root node turns z up into glTF's y up), with normals and
// 32-bit indices; the store's georeference (CRS, frame, origin, geotransform)
// is in the asset's extras.

#include <datatools/Tiler.h>
#include <terrain/Result.h>
#include <terrain/TileStore.h>

#include <array>
#include <cstdint>
#include <optional>
#include <string>

namespace datatools {

struct MeshExportOptions {
  double errorMetres = 1; // > 0: no leaf sample inside the bounds lies farther from the surface, vertically
  // west, south, east, north in the store's source CRS units (lon, lat for a
  // geographic store); none: the whole store.
  std::optional<std::array<double, 4>> bounds;
  bool force = false; // replace an existing file
};

struct MeshExportReport {
  std::int64_t tiles = 0;
  std::int64_t vertices = 0;
  std::int64_t triangles = 0;
  int finestLevel = 0;
  std::int64_t tilesRead = 0; // tiles read from the store, their neighbours included (each once while recent)
};

// Earth's radius the curvature bound takes: the smallest radius of curvature
// of WGS 84 (at the equator, north-south), so the bound holds everywhere.
inline constexpr double kCurvatureRadius = 6335439.0;

terrain::Result<MeshExportReport> exportMesh(const terrain::TileStore& store, const std::string& path,
                                             const MeshExportOptions& options, const Progress& progress);

} // namespace datatools
