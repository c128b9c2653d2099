#pragma once
// Procedural DEM generator behind "parterra-tile synth": a realistic-looking, deterministic
// Int16 GeoTIFF (ridged multifractal mountain ranges blended with fBm hills, plains and a few
// shallow seas), written strip by strip so that any size fits in a small, bounded amount of memory.

#include <terrain/Result.h>

#include <cstdint>
#include <functional>
#include <string>

namespace datatools {

// Options of the procedural DEM ("parterra-tile synth").
constexpr int kMaxSynthSize = 262145; // samples per side; keeps the float noise coordinates precise

struct SynthOptions {
  int size = 4097;        // samples per side (e.g. 2049, 4097, 8193, 16385, 32769)
  std::uint64_t seed = 1; // same seed and size -> same bytes
  double spacing = 30.0;  // metres between samples
  int threads = 2;        // worker threads generating rows
  // Resolution refinement K (1..64): the landscape of a (size - 1) / K + 1 DEM sampled K times
  // finer, with only the finest octaves new. With spacing / K it is the same terrain, covering the
  // same ground, with K^2 times the data (synth --size 16385 --refine 4 --spacing 7.5 against
  // synth --size 4097): what "model only what a scene needs" is measured on.
  int refine = 1;
};

// Writes a procedural, realistic-looking Int16 GeoTIFF DEM to `path` through GDAL:
// projected CRS EPSG:32610 (UTM 10N, metres), north-up geotransform with the given spacing
// (top-left corner of sample (0,0) at x=500000, y=5300000; PixelIsArea, so the centre of sample
// (col,row) is at x = 500000 + (col + 0.5) * spacing, y = 5300000 - (row + 0.5) * spacing),
// nodata not set. Written in strips of rows (never the whole raster in memory), BIGTIFF=IF_SAFER,
// TILED=NO, uncompressed; written to `path + ".partial"` and renamed to `path` only when complete
// (the partial file is removed on failure). `progress(fraction)` is called from the calling thread
// after each strip (may be empty). Errors name the path and what failed (size outside 2..262145,
// spacing not positive, GDAL create/write/close, rename). threads is clamped to 1..64; memory is
// about (threads + 2) strips of ~4 MB plus GDAL's own (~75 MB peak RSS for any size at 2 threads).
// Deterministic: the samples depend only on size, seed and refine (spacing only changes the
// georeferencing), never on the thread count. Errors also name a refine outside 1..64.
terrain::Result<void> synthesize(const std::string& path, const SynthOptions& options,
                                 const std::function<void(double)>& progress);

// The height in metres at sample (col,row) — the same function synthesize() writes; the file holds
// std::lround(std::clamp(synthHeight(options, col, row), -32768.0, 32767.0)).
// Exposed so tests can check the written file (each call rebuilds the parameters: a few
// microseconds, fine for spot checks, not for whole rasters).
double synthHeight(const SynthOptions& options, double col, double row);

} // namespace datatools
