#pragma once
// Shaded-relief previews of height grids (hypsometric tint x Lambert hillshade) as PNG.

#include <terrain/Result.h>

#include <string>
#include <vector>

namespace datatools {

// A height grid in metres, row 0 = north, row-major.
struct HeightGrid {
  int width = 0;
  int height = 0;
  std::vector<float> heights;
  double spacingX = 1;
  double spacingY = 1;
};

// Shaded relief: hypsometric colour ramp (sea blue below 0, greens, browns, grey, white on top,
// relative to min/max) multiplied by a Lambert hillshade (sun azimuth 315 deg, altitude 45 deg,
// normals from central differences with the metric spacings), written as an 8-bit RGB PNG.
// Non-finite heights (nodata) are drawn black and ignored for min/max and the normals.
// Writes to pngPath + ".partial" and renames. Errors (empty or inconsistent grid, image too large
// for PNG encoding in memory, write failure) name the path.
terrain::Result<void> writeShadedRelief(const HeightGrid& grid, const std::string& pngPath);

} // namespace datatools
