#pragma once
// Inspection, verification and export of a tile store.

#include <datatools/Relief.h>
#include <datatools/Tiler.h>
#include <terrain/Result.h>
#include <terrain/TileStore.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace datatools {

// A human-readable summary: source, frame, grid, and per level the tiles,
// stored bytes, heights and the largest geometric error.
std::string describeStore(const terrain::TileStore& store);

// What verifyStore found.
struct VerifyReport {
  std::int64_t tilesChecked = 0;
  std::int64_t failures = 0;
  std::vector<std::string> problems; // the first few, each naming the tile
};

// Reads every tile (checksums, decoding) and checks the invariants: each
// tile's samples lie within its [min, max]; a parent's [min, max] holds its
// children's and its error is never below theirs; a parent's samples are its
// children's even samples; neighbours share identical border samples; index
// entries lie inside the pack, do not overlap and cover it; the manifest's
// codec, filled voids and CRS agree with the tiles (checkStoreCrs).
VerifyReport verifyStore(const terrain::TileStore& store, int threads, const Progress& progress);

// The manifest's crs_wkt is a CRS GDAL reads, of the kind its frame says
// (geographic, projected with the manifest's linear unit); an unreferenced
// store has none. `where` names the manifest in the error.
terrain::Result<void> checkStoreCrs(const terrain::Manifest& m, const std::string& where);

// Writes level `level` as a GeoTIFF of its samples (the leaf level is the
// source grid), through a temporary name renamed when complete.
terrain::Result<void> exportLevel(const terrain::TileStore& store, int level, const std::string& path, bool force,
                                  const Progress& progress);

// The geotransform of a level whose samples are every `step`-th leaf sample
// (pixel-is-area, as GDAL writes it).
std::array<double, 6> levelGeoTransform(const terrain::Manifest& m, std::int64_t step);

// Level `level` as a height grid in metres (data samples only), with its georeference.
terrain::Result<HeightGrid> levelHeights(const terrain::TileStore& store, int level);

// The finest level with at most maxSide samples per side.
int overviewLevel(const terrain::TileStore& store, int maxSide);

} // namespace datatools
