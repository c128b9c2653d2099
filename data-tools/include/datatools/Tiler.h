#pragma once
// The DEM tiler: GDAL rasters in, a quadtree LOD tile store out
// (doc/tile-store.md describes the store, doc/tiler.md the algorithm).
//
// The raster is cut into blocks that fit the memory budget. Each block is read
// in one window (with a margin for void filling), filled, and reduced level by
// level up to its block root; the levels above the blocks are reduced from the
// block roots. Parent samples are the even samples of the level below
// (decimation), so every parent vertex is a true source sample and the leaf
// triangulation refines every coarser one. A tile's geometric error is exact
// (the largest deviation over the leaf samples under it) inside a block, and a
// conservative bound above the blocks (max over children of child error +
// largest child-vertex deviation from the parent surface); it never falls
// below a child's error. doc/tile-store.md has the details.

#include <datatools/DemSource.h>
#include <terrain/Result.h>
#include <terrain/StoreFormat.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace datatools {

constexpr int kMaxVoidRadius = 65536; // samples; keeps window arithmetic far from overflow
constexpr int kMaxThreads = 256;

// What buildStore is asked for: tile size, codec, memory and threads, void filling,
// replacing a store, the inputs' options.
struct TilerOptions {
  int tileSize = 64;                           // cells per tile side, a power of two in [16, 4096]
  terrain::Codec codec = terrain::Codec::Zstd; // tile compression
  std::uint64_t memoryBytes = 1024ull << 20;   // peak memory budget of the whole process
  int threads = 2;                             // tile-encoding threads, in [1, kMaxThreads]
  bool force = false;                          // replace an existing store
  int voidRadius = 256;                        // void-fill search radius, samples, in [1, kMaxVoidRadius]
  SourceOptions source;                        // spacing and height scale for unreferenced rasters
  // Told each of DemSource::warnings() before any tile is made; may be empty.
  std::function<void(const std::string&)> warn;
};

// What buildStore wrote: the store's manifest, its block layout and the pack's size.
struct TilerReport {
  terrain::Manifest manifest;
  int blockLevel = 0; // level of the block roots
  int blockSide = 0;  // leaf samples per block side (cells)
  int blocks = 0;
  std::uint64_t packBytes = 0;
};

// fraction in [0,1] and a short description of the stage. buildStore may
// call it from its read-ahead thread too ("block K/N: filling V voids"
// while block K - 1 is encoded), one call at a time, fractions never falling.
using Progress = std::function<void(double fraction, const std::string& stage)>;

terrain::Result<TilerReport> buildStore(const std::vector<std::string>& inputs, const std::string& output,
                                        const TilerOptions& options, const Progress& progress);

} // namespace datatools
