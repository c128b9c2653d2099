#pragma once
// Relief images of height grids through GDAL's DEM processing
// (GDALDEMProcessing, what gdaldem runs): hillshade, multidirectional
// hillshade, color-relief, and both at once (a tint shaded by the sun), as a
// georeferenced GeoTIFF or a PNG with its georeference in PNG.aux.xml.

#include <terrain/Result.h>

#include <array>
#include <string>
#include <vector>

namespace datatools {

// A height grid in metres, row 0 = north, row-major; NaN where there is none.
struct HeightGrid {
  int width = 0;
  int height = 0;
  std::vector<float> heights;
  double spacingX = 1; // metres between samples on the ground, at the grid's centre
  double spacingY = 1;
  std::array<double, 6> geoTransform{0, 1, 0, 0, 0, -1}; // pixel-is-area, in the CRS's units
  std::string crsWkt;                                    // empty: unreferenced
};

enum class ReliefMode {
  tinted,           // color-relief shaded by hillshade (the renderer's look; the default)
  hillshade,        // gdaldem hillshade: one grey band
  multidirectional, // gdaldem hillshade -multidirectional
  colorRelief,      // gdaldem color-relief: RGB
};
// "tinted", "hillshade", "multidirectional", "color-relief"; an error names the valid ones.
terrain::Result<ReliefMode> parseReliefMode(const std::string& name);

struct ReliefOptions {
  ReliefMode mode = ReliefMode::tinted;
  double azimuth = 315;   // degrees clockwise from north, [0, 360)
  double altitude = 45;   // degrees above the horizon, (0, 90]
  std::string colourFile; // gdaldem's colour-relief text; "": the renderer's (sea at and below 0 m blue)
};

// The renderer's palette as a gdaldem colour file for heights minH..maxH
// (metres): at and below 0 m the sea, then greens, browns, grey and white.
std::string defaultColourFile(double minH, double maxH);

// Writes the relief of `grid` to `path` (.tif/.tiff: GeoTIFF; .png: PNG and
// PNG.aux.xml), at true ground aspect (a geographic grid's columns are
// resampled so that a pixel is as wide on the ground as it is tall), under a
// temporary name renamed when complete. Errors name the path.
terrain::Result<void> writeRelief(const HeightGrid& grid, const ReliefOptions& options, const std::string& path);

} // namespace datatools
