#include <datatools/Relief.h>

#include "GdalErrors.h"

#include <terrain/Process.h>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_string.h>
#include <cpl_vsi.h>
#include <gdal_priv.h>
#include <gdal_utils.h>
#include <ogr_spatialref.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <unistd.h>

namespace datatools {
namespace {

using terrain::fail;
using terrain::Result;

struct Stop {
  double t; // 0..1 over the land's heights
  int r, g, b;
};
// The renderer's land ramp (terrain.frag), lowland to snow.
constexpr Stop kLand[] = {
    {0.00, 46, 107, 51}, {0.25, 120, 153, 77}, {0.50, 158, 128, 82}, {0.80, 133, 115, 107}, {1.00, 245, 245, 250}};

struct DatasetCloser {
  void operator()(GDALDataset* ds) const { GDALClose(ds); }
};
using Dataset = std::unique_ptr<GDALDataset, DatasetCloser>;

// A grid as an in-memory Float32 dataset in metres (no CRS: DEM processing
// then takes the pixel size as ground metres), NaN as no-data.
Dataset metricDataset(const std::vector<float>& heights, int w, int h, double sx, double sy) {
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  Dataset ds(mem->Create("", w, h, 1, GDT_Float32, nullptr));
  if (!ds) {
    return ds;
  }
  double gt[6] = {0, sx, 0, 0, 0, -sy};
  ds->SetGeoTransform(gt);
  GDALRasterBand* band = ds->GetRasterBand(1);
  band->SetNoDataValue(std::numeric_limits<double>::quiet_NaN());
  auto copy = heights;
  if (band->RasterIO(GF_Write, 0, 0, w, h, copy.data(), w, h, GDT_Float32, 0, 0, nullptr) != CE_None) {
    return nullptr;
  }
  return ds;
}

// Columns resampled (linearly; a void next to a sample takes the sample) so
// that a pixel is as wide on the ground as it is tall.
std::vector<float> groundAspect(const HeightGrid& g, int w2) {
  std::vector<float> out(std::size_t(w2) * g.height);
  for (int row = 0; row < g.height; ++row) {
    const float* src = g.heights.data() + std::size_t(row) * g.width;
    for (int c = 0; c < w2; ++c) {
      const double x = std::clamp((c + 0.5) * g.width / w2 - 0.5, 0.0, double(g.width - 1));
      const int i = std::min(static_cast<int>(x), g.width - 2 < 0 ? 0 : g.width - 2);
      const int j = std::min(i + 1, g.width - 1);
      const double f = x - i;
      const float a = src[i], b = src[j];
      out[std::size_t(row) * w2 + c] = std::isnan(a) ? b : std::isnan(b) ? a : float(a + (b - a) * f);
    }
  }
  return out;
}

// Runs gdaldem's `processing` on `source` into an in-memory dataset.
Result<Dataset> demProcessing(GDALDataset* source, const char* processing, const std::vector<std::string>& args,
                              const std::string& colourFile) {
  CPLStringList argv;
  argv.AddString("-of");
  argv.AddString("MEM");
  for (const auto& a : args) {
    argv.AddString(a.c_str());
  }
  GDALDEMProcessingOptions* options = GDALDEMProcessingOptionsNew(argv.List(), nullptr);
  if (options == nullptr) {
    return fail(std::string("gdaldem ") + processing + ": options refused" + GdalErrors::last());
  }
  int usageError = 0;
  const GdalErrors quiet;
  Dataset out(GDALDataset::FromHandle(GDALDEMProcessing("", GDALDataset::ToHandle(source), processing,
                                                        colourFile.empty() ? nullptr : colourFile.c_str(), options,
                                                        &usageError)));
  GDALDEMProcessingOptionsFree(options);
  if (!out || CPLGetLastErrorType() >= CE_Failure) {
    return fail(std::string("gdaldem ") + processing + " failed" + GdalErrors::last());
  }
  return out;
}

// The bytes of band `b` of `ds`.
std::vector<std::uint8_t> bandBytes(GDALDataset* ds, int b) {
  const int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
  std::vector<std::uint8_t> out(std::size_t(w) * h);
  if (ds->GetRasterBand(b)->RasterIO(GF_Read, 0, 0, w, h, out.data(), w, h, GDT_Byte, 0, 0, nullptr) != CE_None) {
    out.clear();
  }
  return out;
}

// The image of `options.mode` from the metric heights, as Byte bands.
Result<std::vector<std::vector<std::uint8_t>>> reliefBands(GDALDataset* heights, const ReliefOptions& options,
                                                           const std::string& colourFile) {
  std::vector<std::vector<std::uint8_t>> bands;
  std::vector<std::uint8_t> shade;
  if (options.mode != ReliefMode::colorRelief) {
    std::vector<std::string> args{"-compute_edges", "-alt", std::to_string(options.altitude)};
    if (options.mode == ReliefMode::multidirectional) {
      args.push_back("-multidirectional");
    } else {
      args.insert(args.end(), {"-az", std::to_string(options.azimuth)});
    }
    auto hill = demProcessing(heights, "hillshade", args, "");
    if (!hill) {
      return fail(hill.error());
    }
    shade = bandBytes(hill->get(), 1);
    if (options.mode != ReliefMode::tinted) {
      bands.push_back(std::move(shade));
      return bands;
    }
  }
  auto colour = demProcessing(heights, "color-relief", {}, colourFile);
  if (!colour) {
    return fail(colour.error());
  }
  for (int b = 1; b <= 3; ++b) {
    bands.push_back(bandBytes(colour->get(), b));
  }
  if (options.mode == ReliefMode::tinted) {
    // The tint lit as the renderer lights it: a quarter ambient, the rest from the sun.
    for (auto& band : bands) {
      for (std::size_t i = 0; i < band.size() && i < shade.size(); ++i) {
        band[i] = static_cast<std::uint8_t>(std::lround(band[i] * (0.25 + 0.75 * shade[i] / 255.0)));
      }
    }
  }
  return bands;
}

// Writes `bands` (w x h Byte) with the georeference through `driver` to
// `path`, under a temporary name; a PNG's .aux.xml goes with it.
Result<void> writeImage(const std::vector<std::vector<std::uint8_t>>& bands, int w, int h,
                        const std::array<double, 6>& gt, const std::string& crsWkt, const std::string& driverName,
                        const std::string& path) {
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  Dataset image(mem->Create("", w, h, int(bands.size()), GDT_Byte, nullptr));
  for (std::size_t b = 0; b < bands.size(); ++b) {
    auto copy = bands[b];
    if (copy.size() != std::size_t(w) * h ||
        image->GetRasterBand(int(b) + 1)->RasterIO(GF_Write, 0, 0, w, h, copy.data(), w, h, GDT_Byte, 0, 0, nullptr) !=
            CE_None) {
      return fail("relief " + path + ": cannot assemble the image" + GdalErrors::last());
    }
    if (bands.size() == 3) {
      image->GetRasterBand(int(b) + 1)->SetColorInterpretation(static_cast<GDALColorInterp>(GCI_RedBand + int(b)));
    }
  }
  if (!crsWkt.empty()) {
    auto g = gt;
    image->SetGeoTransform(g.data());
    OGRSpatialReference srs;
    if (srs.importFromWkt(crsWkt.c_str()) == OGRERR_NONE) {
      image->SetSpatialRef(&srs);
    }
  }
  const std::string extension = std::filesystem::path(path).extension().string();
  terrain::PartialFile partial(path + ".partial-" + std::to_string(::getpid()) + extension);
  terrain::PartialFile partialAux(partial.path() + ".aux.xml");
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName(driverName.c_str());
  const char* gtiff[] = {"COMPRESS=DEFLATE", "TILED=YES", nullptr};
  const GdalErrors quiet;
  Dataset out(driver->CreateCopy(partial.path().c_str(), image.get(), FALSE,
                                 driverName == "GTiff" ? const_cast<char**>(gtiff) : nullptr, nullptr, nullptr));
  bool failed = !out || CPLGetLastErrorType() >= CE_Failure;
  std::string why = GdalErrors::last();
  if (out) {
    CPLErrorReset();
    out.reset(); // closes: the last bytes (and the .aux.xml) are written here
    failed = failed || CPLGetLastErrorType() >= CE_Failure;
    why = why.empty() ? GdalErrors::last() : why;
  }
  if (failed) {
    return fail("relief " + path + ": write failed" + why);
  }
  std::error_code ec;
  std::filesystem::rename(partial.path(), path, ec);
  if (ec) {
    return fail("relief " + path + ": cannot rename into place (" + ec.message() + ")");
  }
  partial.keep();
  if (std::filesystem::exists(partialAux.path())) {
    std::filesystem::rename(partialAux.path(), path + ".aux.xml", ec);
    if (ec) {
      return fail("relief " + path + ".aux.xml: cannot rename into place (" + ec.message() + ")");
    }
    partialAux.keep();
  } else {
    std::filesystem::remove(path + ".aux.xml", ec); // a stale one would place this image elsewhere
  }
  return {};
}

} // namespace

Result<ReliefMode> parseReliefMode(const std::string& name) {
  if (name == "tinted") {
    return ReliefMode::tinted;
  }
  if (name == "hillshade") {
    return ReliefMode::hillshade;
  }
  if (name == "multidirectional") {
    return ReliefMode::multidirectional;
  }
  if (name == "color-relief") {
    return ReliefMode::colorRelief;
  }
  return fail("'" + name + "' is not a relief mode (expected tinted, hillshade, multidirectional or color-relief)");
}

std::string defaultColourFile(double minH, double maxH) {
  const double low = std::max(minH, 0.0), range = std::max(maxH - low, 1.0);
  std::string text = "nv 0 0 0\n";
  char line[96];
  std::snprintf(line, sizeof line, "%.3f 26 46 92\n0 41 82 143\n", std::min(minH, -1.0) - 1.0);
  text += line; // the sea, at and below 0 m, darker with depth
  for (const Stop& s : kLand) {
    std::snprintf(line, sizeof line, "%.3f %d %d %d\n", std::max(low + s.t * range, 0.01 + s.t), s.r, s.g, s.b);
    text += line;
  }
  return text;
}

Result<void> writeRelief(const HeightGrid& grid, const ReliefOptions& options, const std::string& path) {
  GDALAllRegister();
  if (grid.width <= 0 || grid.height <= 0 || grid.heights.size() != std::size_t(grid.width) * grid.height) {
    return fail("relief " + path + ": empty or inconsistent height grid (" + std::to_string(grid.width) + "x" +
                std::to_string(grid.height) + ", " + std::to_string(grid.heights.size()) + " heights)");
  }
  std::string extension = std::filesystem::path(path).extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  const std::string driver = extension == ".png" ? "PNG" : "GTiff";
  if (!(options.azimuth >= 0 && options.azimuth < 360) || !(options.altitude > 0 && options.altitude <= 90)) {
    return fail("relief " + path + ": sun azimuth " + std::to_string(options.azimuth) + " and altitude " +
                std::to_string(options.altitude) + " (expected [0, 360) and (0, 90] degrees)");
  }
  std::string colourFile = options.colourFile;
  const std::string vsiColours = "/vsimem/parterra-relief-colours-" + std::to_string(::getpid()) + ".txt";
  if (colourFile.empty() && options.mode != ReliefMode::hillshade && options.mode != ReliefMode::multidirectional) {
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    for (const float v : grid.heights) {
      lo = std::isnan(v) ? lo : std::min(lo, v);
      hi = std::isnan(v) ? hi : std::max(hi, v);
    }
    const std::string text = defaultColourFile(lo <= hi ? lo : 0.0, lo <= hi ? hi : 1.0);
    VSILFILE* f = VSIFileFromMemBuffer(vsiColours.c_str(), reinterpret_cast<GByte*>(CPLStrdup(text.c_str())),
                                       vsi_l_offset(text.size()), TRUE);
    VSIFCloseL(f);
    colourFile = vsiColours;
  } else if (!colourFile.empty() && !std::filesystem::is_regular_file(colourFile)) {
    return fail("relief: colour file " + colourFile + ": " + terrain::pathKind(colourFile) +
                ", expected gdaldem's colour-relief text (HEIGHT R G B per line)");
  }
  // True ground aspect: as many columns as the ground is wide in rows' units.
  const double ratio = grid.spacingX / grid.spacingY;
  const int w2 =
      std::abs(ratio - 1) > 1e-3 ? std::max(1, static_cast<int>(std::lround(grid.width * ratio))) : grid.width;
  const std::vector<float> heights = w2 == grid.width ? grid.heights : groundAspect(grid, w2);
  Dataset metric = metricDataset(heights, w2, grid.height, grid.spacingX * grid.width / w2, grid.spacingY);
  if (!metric) {
    VSIUnlink(vsiColours.c_str());
    return fail("relief " + path + ": cannot hold the heights in memory" + GdalErrors::last());
  }
  auto bands = reliefBands(metric.get(), options, colourFile);
  VSIUnlink(vsiColours.c_str());
  if (!bands) {
    return fail("relief " + path + ": " + bands.error() +
                (options.colourFile.empty() ? "" : " (colour file " + options.colourFile + ")"));
  }
  auto gt = grid.geoTransform;
  gt[1] *= double(grid.width) / w2;
  return writeImage(*bands, w2, grid.height, gt, grid.crsWkt, driver, path);
}

} // namespace datatools
