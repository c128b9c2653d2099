#pragma once
// DemSource: one or more GDAL rasters read as a single grid of raw samples.
//
// Several inputs become one mosaic: they must share CRS, sample spacing,
// sample type and grid alignment (gaps between them are no-data, as
// gdalbuildvrt makes them, unless SourceOptions::refuseGaps), and
// agree wherever they overlap (SRTM neighbours share one edge row or column:
// it appears once in the mosaic, taken from whichever input has it valid).
// Reading is windowed; the object is safe to read from several threads (GDAL
// access is serialised inside).

#include <terrain/Result.h>
#include <terrain/StoreFormat.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace datatools {

// Heights beyond this many metres from sea level are no terrain on Earth: a
// sample that far out and not declared no-data is refused as bad input.
constexpr double kMaxPlausibleHeight = 20000.0;

// What the user says of the inputs, over what they declare: spacing, height scale and offset, one more no-data value.
struct SourceOptions {
  double spacing = 0;                 // metres between samples, for unreferenced rasters only (0: not given)
  std::optional<double> heightScale;  // metres per raw unit (finite, non-zero); default: the band's scale and unit
  std::optional<double> heightOffset; // metres added after scaling (finite); default: the band's offset
  std::optional<double> nodata;       // raw value that is a void, besides each input's own (inf: infinities)
  bool refuseGaps = false;            // a mosaic must cover its rectangle (else its gaps are no-data)
};

class DemSource {
public:
  static terrain::Result<DemSource> open(const std::vector<std::string>& paths, const SourceOptions& options);
  DemSource(DemSource&&) noexcept;
  DemSource& operator=(DemSource&&) noexcept;
  ~DemSource();

  int width() const;
  int height() const;
  // The georeferencing, units and sample type of the mosaic, as manifest fields
  // (sources, crsWkt, geoTransform, frame, frameOrigin, spacing, linearUnit,
  // heightScale, heightOffset, sampleType, width, height, sourceBounds).
  const terrain::Manifest& description() const;
  // True when any input declares a no-data value (voids are possible).
  bool mayHaveVoids() const;
  // What looks wrong with the inputs but may be meant, one sentence each
  // naming the input: bands after the first (an RGB image is no DEM), pixels
  // finer than any DEM (degree-sized values in a metric CRS).
  const std::vector<std::string>& warnings() const;

  // Reads the window [x0, x0+w) x [y0, y0+h) (inside the raster) as raw
  // values into `raw` (w*h, row-major); `voids[i]` is set to 1 where no input
  // holds a valid sample, else 0. NaN, the inputs' no-data values and
  // SourceOptions::nodata (any number, an infinity, or NaN) are voids
  // (every infinity too where no-data is declared); any other sample whose height is not finite or is beyond
  // kMaxPlausibleHeight is an error naming the input and the sample.
  terrain::Result<void> read(int x0, int y0, int w, int h, float* raw, std::uint8_t* voids) const;

private:
  struct State;
  explicit DemSource(std::unique_ptr<State> s);
  std::unique_ptr<State> state_;
};

} // namespace datatools
