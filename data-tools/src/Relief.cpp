#include <datatools/Relief.h>

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <limits>
#include <system_error>

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Wcast-qual"
#pragma GCC diagnostic ignored "-Wdouble-promotion"
#endif
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>

#include <terrain/Process.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace datatools {
namespace {

struct ColourStop {
  double t;
  double r;
  double g;
  double b;
};

// Land tint from the lowest to the highest land height.
constexpr std::array<ColourStop, 8> kLandRamp{{
    {0.00, 70, 125, 72},   // lowland green
    {0.10, 104, 150, 82},  // green
    {0.25, 170, 178, 108}, // yellow-green
    {0.40, 180, 146, 96},  // light brown
    {0.55, 146, 106, 74},  // brown
    {0.70, 132, 120, 110}, // grey-brown
    {0.85, 186, 184, 182}, // grey
    {1.00, 255, 255, 255}, // snow
}};

constexpr ColourStop kShallowSea{0.0, 120, 172, 214};
constexpr ColourStop kDeepSea{1.0, 36, 78, 150};

ColourStop lerp(const ColourStop& a, const ColourStop& b, double t) {
  return {t, a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t};
}

ColourStop landColour(double t) {
  t = std::clamp(t, 0.0, 1.0);
  for (std::size_t i = 1; i < kLandRamp.size(); ++i) {
    if (t <= kLandRamp[i].t) {
      const ColourStop& a = kLandRamp[i - 1];
      const ColourStop& b = kLandRamp[i];
      return lerp(a, b, (t - a.t) / (b.t - a.t));
    }
  }
  return kLandRamp.back();
}

std::uint8_t toByte(double v) { return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 255.0))); }

terrain::Result<void> writeImpl(const HeightGrid& grid, const std::string& pngPath) {
  const int w = grid.width;
  const int h = grid.height;
  const std::size_t count = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);

  // Height range of the finite samples.
  double minH = std::numeric_limits<double>::infinity();
  double maxH = -std::numeric_limits<double>::infinity();
  for (float v : grid.heights) {
    if (std::isfinite(v)) {
      minH = std::min(minH, static_cast<double>(v));
      maxH = std::max(maxH, static_cast<double>(v));
    }
  }
  const bool anyFinite = minH <= maxH;
  // Land is tinted from max(min, 0) to max; sea (below 0) from 0 down to min.
  const double landLow = anyFinite ? std::max(minH, 0.0) : 0.0;
  const double landRange = anyFinite && maxH > landLow ? maxH - landLow : 1.0;
  const double seaDepth = anyFinite && minH < 0.0 ? -minH : 1.0;

  // Sun at azimuth 315 deg (north-west), altitude 45 deg; x = east, y = north, z = up.
  const double pi = 3.14159265358979323846;
  const double azimuth = 315.0 * pi / 180.0;
  const double altitude = 45.0 * pi / 180.0;
  const double lx = std::sin(azimuth) * std::cos(altitude);
  const double ly = std::cos(azimuth) * std::cos(altitude);
  const double lz = std::sin(altitude);
  const double sx = grid.spacingX > 0.0 && std::isfinite(grid.spacingX) ? grid.spacingX : 1.0;
  const double sy = grid.spacingY > 0.0 && std::isfinite(grid.spacingY) ? grid.spacingY : 1.0;

  std::vector<std::uint8_t> rgb(count * 3);
  const float* z = grid.heights.data();
  auto at = [&](int col, int row) {
    return z[static_cast<std::size_t>(row) * static_cast<std::size_t>(w) + static_cast<std::size_t>(col)];
  };
  for (int row = 0; row < h; ++row) {
    const int rn = std::max(row - 1, 0); // north neighbour
    const int rs = std::min(row + 1, h - 1);
    for (int col = 0; col < w; ++col) {
      std::uint8_t* px =
          &rgb[(static_cast<std::size_t>(row) * static_cast<std::size_t>(w) + static_cast<std::size_t>(col)) * 3];
      const double centre = at(col, row);
      if (!std::isfinite(centre)) {
        px[0] = px[1] = px[2] = 0;
        continue;
      }
      const int cw = std::max(col - 1, 0);
      const int ce = std::min(col + 1, w - 1);
      auto valueOr = [&](int c, int r) {
        const double v = at(c, r);
        return std::isfinite(v) ? v : centre;
      };
      const double dzdx = ce > cw ? (valueOr(ce, row) - valueOr(cw, row)) / (static_cast<double>(ce - cw) * sx) : 0.0;
      // Row index grows southwards, so north-minus-south gives dz/dy with y pointing north.
      const double dzdy = rs > rn ? (valueOr(col, rn) - valueOr(col, rs)) / (static_cast<double>(rs - rn) * sy) : 0.0;
      const double nlen = std::sqrt(dzdx * dzdx + dzdy * dzdy + 1.0);
      const double lambert = std::max(0.0, (-dzdx * lx - dzdy * ly + lz) / nlen);
      const double shade = 0.25 + 0.75 * lambert;

      ColourStop c;
      if (centre < 0.0) {
        c = lerp(kShallowSea, kDeepSea, std::clamp(-centre / seaDepth, 0.0, 1.0));
      } else {
        c = landColour((centre - landLow) / landRange);
      }
      px[0] = toByte(c.r * shade);
      px[1] = toByte(c.g * shade);
      px[2] = toByte(c.b * shade);
    }
  }

  // Encoded in memory, then written with every write checked (stb's file
  // writer does not report a full disk) under a temporary name and renamed.
  std::vector<unsigned char> png;
  auto append = [](void* context, void* data, int size) {
    auto* out = static_cast<std::vector<unsigned char>*>(context);
    out->insert(out->end(), static_cast<unsigned char*>(data), static_cast<unsigned char*>(data) + size);
  };
  if (stbi_write_png_to_func(append, &png, w, h, 3, rgb.data(), w * 3) == 0) {
    return terrain::fail("relief " + pngPath + ": cannot encode the PNG");
  }
  if (auto written = terrain::writeFileAtomically(
          pngPath, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
      !written) {
    return terrain::fail("relief " + written.error());
  }
  return {};
}

} // namespace

terrain::Result<void> writeShadedRelief(const HeightGrid& grid, const std::string& pngPath) {
  if (grid.width <= 0 || grid.height <= 0) {
    return terrain::fail("relief " + pngPath + ": empty height grid (" + std::to_string(grid.width) + "x" +
                         std::to_string(grid.height) + ")");
  }
  const std::size_t count = static_cast<std::size_t>(grid.width) * static_cast<std::size_t>(grid.height);
  if (grid.heights.size() != count) {
    return terrain::fail("relief " + pngPath + ": height grid is " + std::to_string(grid.width) + "x" +
                         std::to_string(grid.height) + " but holds " + std::to_string(grid.heights.size()) +
                         " heights");
  }
  // stb_image_write encodes the whole PNG in memory with int sizes.
  if ((static_cast<std::size_t>(grid.width) * 3 + 1) * static_cast<std::size_t>(grid.height) >
      static_cast<std::size_t>(INT_MAX / 2)) {
    return terrain::fail("relief " + pngPath + ": " + std::to_string(grid.width) + "x" + std::to_string(grid.height) +
                         " is too large for a PNG preview (downsample first)");
  }
  try {
    return writeImpl(grid, pngPath);
  } catch (const std::exception& e) {
    return terrain::fail("relief " + pngPath + ": " + e.what());
  }
}

} // namespace datatools
