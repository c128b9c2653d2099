#include <datatools/DemSource.h>

#include "GdalErrors.h"

#include <terrain/GeoFrame.h>
#include <terrain/Process.h>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_vsi.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <set>

namespace datatools {

using terrain::fail;
using terrain::Result;

namespace {

struct Input {
  std::string path;
  std::unique_ptr<GDALDataset> ds;
  GDALRasterBand* band = nullptr;
  int width = 0;
  int height = 0;
  std::array<double, 6> gt{};
  bool hasGeoTransform = false;
  int ox = 0; // pixel offset in the mosaic
  int oy = 0;
  bool hasNodata = false;
  double nodata = 0;
  GDALDataType type = GDT_Unknown;

  std::string openMessage;    // what GDAL said while opening it (" (GDAL: ...)"), "" when nothing
  bool hasUserNodata = false; // --nodata, on top of the file's own
  float userNodata = 0;
  double scale = 1; // metres per raw unit and offset, for the plausibility check
  double offset = 0;

  enum class Sample { Valid, Void, Implausible };

  Sample classify(float v) const {
    if (std::isnan(v)) {
      return Sample::Void; // no height at all
    }
    // Compared as the samples are read (float): a double no-data value such
    // as -3.40282346639e+38 or -2147483647 is not exact in float.
    if ((hasNodata && v == static_cast<float>(nodata)) || (hasUserNodata && v == userNodata)) {
      return Sample::Void;
    }
    // No terrain lies 32 km below the sea: SRTM's -32768 and EarthExplorer's
    // -32767 are voids even where a file forgets to declare them.
    if (type == GDT_Int16 && v <= -32767.0f) {
      return Sample::Void;
    }
    if (std::isinf(v)) {
      return hasNodata || hasUserNodata ? Sample::Void : Sample::Implausible;
    }
    // Folded into the read pass: an undeclared void marker (-FLT_MAX, 9999999)
    // must not become a mountain in the store.
    const double h = double(v) * scale + offset;
    return std::abs(h) <= kMaxPlausibleHeight ? Sample::Valid : Sample::Implausible;
  }

  // The error for an implausible sample at (column, row) of this input.
  std::string implausible(float v, std::int64_t column, std::int64_t row) const {
    const double metres = double(v) * scale + offset;
    char text[64];
    if (scale == 1 && offset == 0) {
      std::snprintf(text, sizeof text, "%.8g", metres);
    } else {
      std::snprintf(text, sizeof text, "%.8g (raw %.8g)", metres, double(v));
    }
    // An infinity is declared with --nodata inf (or -inf): then every infinity is a void, as NaN always is.
    char raw[32];
    std::snprintf(raw, sizeof raw, "%.9g", double(v));
    const std::string declare = std::string("--nodata ") + (std::isinf(v) ? (v > 0 ? "inf" : "-inf") : raw);
    return std::filesystem::path(path).filename().string() + ": height " + text + " at column " +
           std::to_string(column) + ", row " + std::to_string(row) + " is not a plausible height (|h| > " +
           std::to_string(static_cast<int>(kMaxPlausibleHeight)) + " m); declare it no-data (" + declare +
           ") or fix the input (" + path + ")";
  }
};

// Metres per unit of a band's unit type; 0 when unknown. No unit is taken
// for metres, as every DEM format here means it.
double metreFactor(std::string unit) {
  std::transform(unit.begin(), unit.end(), unit.begin(), [](unsigned char c) { return std::tolower(c); });
  if (unit.empty() || unit == "m" || unit == "metre" || unit == "meter" || unit == "metres" || unit == "meters") {
    return 1.0;
  }
  if (unit == "ft" || unit == "foot" || unit == "feet" || unit == "us survey foot") {
    return 0.3048;
  }
  return 0.0;
}

bool nearlyEqual(double a, double b, double rel) { return std::abs(a - b) <= rel * std::max(std::abs(a), std::abs(b)); }

// Refuses an empty input list and out-of-range source options.
Result<void> checkOptions(const std::vector<std::string>& paths, const SourceOptions& options) {
  if (paths.empty()) {
    return fail("no input rasters given");
  }
  if (options.spacing != 0 && !(options.spacing > 1e-6 && options.spacing <= 1e6)) {
    return fail("spacing " + std::to_string(options.spacing) + " is not a finite number in (1e-6, 1e6] metres");
  }
  if (options.heightScale && !(std::isfinite(*options.heightScale) && *options.heightScale != 0)) {
    return fail("height scale " + std::to_string(*options.heightScale) + " is not a finite, non-zero number");
  }
  if (options.heightOffset && !std::isfinite(*options.heightOffset)) {
    return fail("height offset " + std::to_string(*options.heightOffset) + " is not a finite number");
  }
  return {};
}

// A path in one of GDAL's virtual file systems ("/vsizip/...", "/vsimem/...").
bool isVirtual(const std::string& path) { return path.rfind("/vsi", 0) == 0; }

// The path a manifest records for an input: absolute, also inside an archive
// (/vsizip/a.zip/x.hgt is /vsizip//abs/a.zip/x.hgt); other virtual paths as given.
std::string recordedPath(const std::string& path) {
  if (!isVirtual(path)) {
    return std::filesystem::absolute(path).string();
  }
  for (const std::string prefix : {"/vsizip/", "/vsigzip/", "/vsitar/", "/vsi7z/", "/vsirar/"}) {
    if (path.rfind(prefix, 0) == 0 && path.size() > prefix.size() && path[prefix.size()] != '/' &&
        path[prefix.size()] != '{') {
      return prefix + std::filesystem::absolute(path.substr(prefix.size())).string();
    }
  }
  return path;
}

// The bytes of an input, real or virtual (0 when unknown).
std::uint64_t inputBytes(const std::string& path) {
  VSIStatBufL st{};
  return VSIStatL(path.c_str(), &st) == 0 ? static_cast<std::uint64_t>(st.st_size) : 0;
}

// For a file GDAL cannot open whose size is an SRTM tile's (1201^2 or 3601^2
// big-endian Int16): GDAL's SRTM driver reads it only under its NxxEyyy.hgt
// name, which holds its georeference. "" otherwise.
std::string srtmNameHint(const std::string& path) {
  const std::uint64_t bytes = inputBytes(path);
  for (const int side : {1201, 3601}) {
    if (bytes == std::uint64_t(side) * side * 2) {
      return "; its size (" + std::to_string(bytes) + " bytes) is an SRTM " + (side == 1201 ? "3" : "1") +
             "-arc-second tile's, which GDAL's SRTM driver reads only under its own name, NxxEyyy.hgt (the name "
             "holds the tile's position): rename or link it, e.g. as N27E086.hgt";
    }
  }
  return "";
}

// Why a raster may have lost its georeference: its last row cannot be read
// (`certain`), or GDAL complained while opening it. "" when neither.
std::string damage(const Input& in, bool& certain) {
  std::vector<float> row(static_cast<std::size_t>(in.width));
  GdalErrors errors;
  certain = in.band->RasterIO(GF_Read, 0, in.height - 1, in.width, 1, row.data(), in.width, 1, GDT_Float32, 0, 0,
                              nullptr) != CE_None;
  if (certain) {
    return "; it is truncated or damaged: its last row (" + std::to_string(in.height - 1) + ") cannot be read" +
           GdalErrors::last();
  }
  return in.openMessage.empty() ? "" : "; it may be truncated or damaged" + in.openMessage;
}

// Opens one input and checks that it is a north-up raster of real samples.
Result<Input> openInput(const std::string& path, const SourceOptions& options) {
  Input in;
  in.path = path;
  std::error_code ec;
  // GDAL's virtual file systems (/vsizip/, /vsigzip/, /vsitar/, /vsimem/,
  // /vsicurl/, ...) are GDAL's to open: it says what failed.
  if (!isVirtual(path) && !std::filesystem::is_regular_file(path, ec)) {
    return fail(path + ": " + terrain::pathKind(path) + ", expected a raster file (.hgt, GeoTIFF, PNG, ...)");
  }
  GdalErrors errors;
  in.ds.reset(GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!in.ds) {
    VSIStatBufL st{};
    if (isVirtual(path) && VSIStatL(path.c_str(), &st) != 0) {
      return fail(path + ": GDAL finds no such file (in its virtual file system " +
                  path.substr(0, path.find('/', 1) + 1) + ")" + GdalErrors::last());
    }
    return fail(path + ": not a raster GDAL can read" + GdalErrors::last() + srtmNameHint(path));
  }
  in.openMessage = GdalErrors::last();
  if (in.ds->GetRasterCount() < 1) {
    return fail(path + ": has no raster band (expected a one-band elevation raster)");
  }
  in.band = in.ds->GetRasterBand(1);
  in.width = in.ds->GetRasterXSize();
  in.height = in.ds->GetRasterYSize();
  if (in.width < 2 || in.height < 2) {
    return fail(path + ": raster of " + std::to_string(in.width) + "x" + std::to_string(in.height) +
                " samples (expected at least 2x2)");
  }
  in.type = in.band->GetRasterDataType();
  if (GDALDataTypeIsComplex(in.type) != 0) {
    return fail(path + ": complex samples (expected real elevation values)");
  }
  int has = 0;
  in.nodata = in.band->GetNoDataValue(&has);
  in.hasNodata = has != 0;
  in.hasGeoTransform = in.ds->GetGeoTransform(in.gt.data()) == CE_None;
  if (in.hasGeoTransform && (in.gt[2] != 0 || in.gt[4] != 0)) {
    return fail(path + ": rotated geotransform (expected a north-up raster)");
  }
  if (in.hasGeoTransform && (in.gt[1] <= 0 || in.gt[5] >= 0)) {
    return fail(path + ": geotransform is not north-up (pixel size " + std::to_string(in.gt[1]) + " x " +
                std::to_string(in.gt[5]) + ")");
  }
  in.hasUserNodata = options.nodata.has_value();
  in.userNodata = static_cast<float>(options.nodata.value_or(0.0));
  return in;
}

// Bands after the first, or colours for samples: what an image has and a DEM
// has not. Heights are still read from band 1; the warning says so.
void noteBands(const Input& in, std::vector<std::string>& warnings) {
  const int bands = in.ds->GetRasterCount();
  const GDALColorInterp colour = in.band->GetColorInterpretation();
  if (bands > 1) {
    std::string kinds;
    for (int b = 1; b <= bands; ++b) {
      kinds += (b > 1 ? ", " : "") +
               std::string(GDALGetColorInterpretationName(in.ds->GetRasterBand(b)->GetColorInterpretation()));
    }
    warnings.push_back(
        in.path + ": has " + std::to_string(bands) + " bands (" + kinds + "); heights are read from band 1 alone" +
        (colour == GCI_RedBand || colour == GCI_PaletteIndex ? ", and bands of colour look like an image, not a DEM"
                                                             : ""));
  } else if (colour == GCI_PaletteIndex || in.band->GetColorTable() != nullptr) {
    warnings.push_back(in.path + ": its band has a colour table: a paletted image, not a DEM? Its indices are read "
                                 "as heights");
  }
}

// Pixels finer than any DEM: 1 cm on the ground, or 1e-7 degrees. The usual
// cause is a geotransform in degrees under a metric CRS (SRTM's 0.000833 as
// metres makes a DEM 1 m across) or one edited by hand.
void notePixelSize(const Input& first, const terrain::Manifest& d, std::vector<std::string>& warnings) {
  const double width = d.geoTransform[1], height = -d.geoTransform[5];
  char text[256];
  if (d.frame == terrain::FrameKind::Projected && std::min(width, height) * d.linearUnit < 0.01) {
    std::snprintf(text, sizeof text,
                  "pixels of %.3g x %.3g m in a projected CRS make the whole raster %.3g x %.3g m: finer than any "
                  "DEM (degree-sized pixels under a metric CRS? check its CRS)",
                  width * d.linearUnit, height * d.linearUnit, width * d.linearUnit * d.width,
                  height * d.linearUnit * d.height);
    warnings.push_back(first.path + ": " + text);
  } else if (d.frame == terrain::FrameKind::Geographic && std::min(width, height) < 1e-7) {
    std::snprintf(text, sizeof text,
                  "pixels of %.3g x %.3g degrees (%.3g m) are finer than any DEM (a damaged geotransform?)", width,
                  height, width * 111320.0);
    warnings.push_back(first.path + ": " + text);
  }
}

// The same file twice (by name, link or another path) is no mosaic.
Result<void> checkDistinct(const std::vector<std::string>& paths) {
  for (std::size_t i = 0; i < paths.size(); ++i) {
    for (std::size_t j = i + 1; j < paths.size(); ++j) {
      std::error_code ec;
      if (paths[i] == paths[j] || std::filesystem::equivalent(paths[i], paths[j], ec)) {
        return fail(paths[j] + ": the same file as " + paths[i] + ", given twice (a mosaic takes each input once)");
      }
    }
  }
  return {};
}

// Whether an input has a CRS (`srs`, its own) and a geotransform.
bool georeferenced(const Input& in, const OGRSpatialReference* srs) {
  return srs != nullptr && !srs->IsEmpty() && in.hasGeoTransform;
}

// Checks that the inputs after the first share its CRS, resolution, vertical
// mapping and sample type (`firstSrs`: the first's CRS, `referenced`: whether
// it is georeferenced).
Result<void> checkMosaic(const std::vector<Input>& inputs, const OGRSpatialReference* firstSrs, bool referenced) {
  const Input& first = inputs.front();
  for (std::size_t i = 1; i < inputs.size(); ++i) {
    const Input& in = inputs[i];
    const OGRSpatialReference* srs = in.ds->GetSpatialRef();
    const bool ref = georeferenced(in, srs);
    if (!referenced || !ref) {
      const Input& bare = referenced ? in : first;
      bool certain = false;
      return fail(in.path + ": cannot mosaic with " + first.path +
                  ": mosaic inputs must be georeferenced (CRS and geotransform), and " + bare.path + " is not" +
                  damage(bare, certain));
    }
    if (!srs->IsSame(firstSrs)) {
      return fail(in.path + ": CRS differs from " + first.path + "'s (mosaic inputs must share one CRS)");
    }
    if (!nearlyEqual(in.gt[1], first.gt[1], 1e-9) || !nearlyEqual(in.gt[5], first.gt[5], 1e-9)) {
      return fail(in.path + ": sample spacing " + std::to_string(in.gt[1]) + " x " + std::to_string(-in.gt[5]) +
                  " differs from " + first.path + "'s " + std::to_string(first.gt[1]) + " x " +
                  std::to_string(-first.gt[5]) + " (mosaic inputs must share one resolution)");
    }
    int okA = 0, okB = 0;
    const double scaleA = first.band->GetScale(&okA), scaleB = in.band->GetScale(&okB);
    const double offsetA = first.band->GetOffset(&okA), offsetB = in.band->GetOffset(&okB);
    if (scaleA != scaleB || offsetA != offsetB ||
        metreFactor(first.band->GetUnitType()) != metreFactor(in.band->GetUnitType())) {
      return fail(in.path + ": vertical unit, scale or offset (" + in.band->GetUnitType() + ", " +
                  std::to_string(scaleB) + ", " + std::to_string(offsetB) + ") differ from " + first.path + "'s (" +
                  first.band->GetUnitType() + ", " + std::to_string(scaleA) + ", " + std::to_string(offsetA) + ")");
    }
    if (in.type != first.type) {
      return fail(in.path + ": sample type " + GDALGetDataTypeName(in.type) + " differs from " + first.path + "'s " +
                  GDALGetDataTypeName(first.type));
    }
  }
  return {};
}

// The mosaic grid: its north-west corner (in the inputs' CRS) and its size in samples.
struct MosaicGrid {
  double west = 0;
  double north = 0;
  int width = 0;
  int height = 0;
};

// Places every input on the mosaic grid (sets its ox, oy).
Result<MosaicGrid> placeInputs(std::vector<Input>& inputs) {
  const Input& first = inputs.front();
  MosaicGrid g;
  g.west = first.gt[0];
  g.north = first.gt[3];
  for (const Input& in : inputs) {
    g.west = std::min(g.west, in.gt[0]);
    g.north = std::max(g.north, in.gt[3]);
  }
  for (Input& in : inputs) {
    const double fx = (in.gt[0] - g.west) / first.gt[1];
    const double fy = (in.gt[3] - g.north) / first.gt[5];
    if (std::abs(fx - std::round(fx)) > 1e-3 || std::abs(fy - std::round(fy)) > 1e-3) {
      return fail(in.path + ": not aligned with the other inputs' sample grid (offset of " + std::to_string(fx) +
                  " x " + std::to_string(fy) + " samples)");
    }
    in.ox = static_cast<int>(std::lround(fx));
    in.oy = static_cast<int>(std::lround(fy));
    g.width = std::max(g.width, in.ox + in.width);
    g.height = std::max(g.height, in.oy + in.height);
  }
  return g;
}

// The gaps of a mosaic: the cells of the grid of input edges that no input
// covers, as samples, with the first of them.
struct Gaps {
  std::int64_t samples = 0; // in no input
  std::int64_t total = 0;   // of the mosaic
  std::string first;        // "mosaic samples X0..X1 x Y0..Y1"
  int cells = 0;
};

Gaps findGaps(const std::vector<Input>& inputs, int mosaicW, int mosaicH) {
  std::set<int> xs{0, mosaicW}, ys{0, mosaicH};
  for (const Input& in : inputs) {
    xs.insert({in.ox, in.ox + in.width});
    ys.insert({in.oy, in.oy + in.height});
  }
  Gaps g;
  g.total = std::int64_t{mosaicW} * mosaicH;
  for (auto x = xs.begin(); std::next(x) != xs.end(); ++x) {
    for (auto y = ys.begin(); std::next(y) != ys.end(); ++y) {
      const bool covered = std::any_of(inputs.begin(), inputs.end(), [&](const Input& in) {
        return in.ox <= *x && *std::next(x) <= in.ox + in.width && in.oy <= *y && *std::next(y) <= in.oy + in.height;
      });
      if (!covered) {
        g.samples += std::int64_t{*std::next(x) - *x} * (*std::next(y) - *y);
        if (g.cells++ == 0) {
          g.first = "mosaic samples " + std::to_string(*x) + ".." + std::to_string(*std::next(x) - 1) + " x " +
                    std::to_string(*y) + ".." + std::to_string(*std::next(y) - 1);
        }
      }
    }
  }
  return g;
}

// Gaps in a mosaic are no-data, as gdalbuildvrt makes them (filled from
// their neighbours, or refused by the void filler beyond its radius), with
// a warning; refused with --refuse-gaps, and always where the inputs cover
// less than a tenth of their rectangle (they are no neighbours).
Result<void> checkCoverage(const std::vector<Input>& inputs, int mosaicW, int mosaicH, bool refuseGaps,
                           std::vector<std::string>& warnings) {
  const Gaps g = findGaps(inputs, mosaicW, mosaicH);
  if (g.cells == 0) {
    return {};
  }
  std::string names;
  for (const Input& in : inputs) {
    names += (names.empty() ? "" : ", ") + in.path;
  }
  const double share = 100.0 * double(g.samples) / double(g.total);
  char text[160];
  std::snprintf(text, sizeof text, "%s%s (%.1f %% of the %dx%d mosaic)", g.first.c_str(),
                g.cells > 1 ? (" and " + std::to_string(g.cells - 1) + " more rectangle(s)").c_str() : "", share,
                mosaicW, mosaicH);
  if (refuseGaps) {
    return fail(names + ": the inputs leave a gap: " + text +
                " in no input (--refuse-gaps: the inputs must cover "
                "a full rectangle)");
  }
  if (share > 90.0) {
    return fail(names + ": the inputs leave " + text +
                " in no input: too far apart to mosaic (at most 90 % of a "
                "mosaic may be gap)");
  }
  warnings.push_back(names + ": the inputs leave a gap: " + text +
                     " in no input: no-data there, filled from the neighbours within --void-radius (--refuse-gaps "
                     "refuses such a mosaic)");
  return {};
}

// Vertical scale, known before any sample is read (for the plausibility
// check): the user's, else the band's scale/offset and unit. A given
// --height-scale takes over the vertical mapping (its offset is
// --height-offset or 0); a given --height-offset replaces the band's alone.
// Sets d.heightScale and d.heightOffset, and every input's scale and offset.
Result<void> setVerticalScale(std::vector<Input>& inputs, const SourceOptions& options, terrain::Manifest& d) {
  const Input& first = inputs.front();
  if (options.heightScale) {
    d.heightScale = *options.heightScale;
    d.heightOffset = options.heightOffset.value_or(0.0);
  } else {
    const double factor = metreFactor(first.band->GetUnitType());
    if (factor == 0.0) {
      return fail(first.path + ": vertical unit '" + first.band->GetUnitType() +
                  "' is not metres or feet; give --height-scale");
    }
    int ok = 0;
    const double scale = first.band->GetScale(&ok);
    d.heightScale = (ok != 0 && scale != 0 ? scale : 1.0) * factor;
    const double offset = first.band->GetOffset(&ok);
    d.heightOffset = options.heightOffset.value_or(ok != 0 ? offset * factor : 0.0);
  }
  if (!std::isfinite(d.heightScale) || d.heightScale == 0 || !std::isfinite(d.heightOffset)) {
    return fail(first.path + ": vertical scale " + std::to_string(d.heightScale) + " and offset " +
                std::to_string(d.heightOffset) + " are not finite (and a non-zero scale); give --height-scale");
  }
  for (Input& in : inputs) {
    in.scale = d.heightScale;
    in.offset = d.heightOffset;
  }
  return {};
}

// The mosaic's size, its sources and its sample type, into `d`.
void describeSources(const std::vector<Input>& inputs, const MosaicGrid& grid, terrain::Manifest& d) {
  d.width = grid.width;
  d.height = grid.height;
  for (const Input& in : inputs) {
    d.sources.push_back({recordedPath(in.path), inputBytes(in.path), in.width, in.height});
  }
  switch (inputs.front().type) {
  case GDT_Byte:
  case GDT_Int16: d.sampleType = terrain::SampleType::Int16; break;
  case GDT_UInt16: d.sampleType = terrain::SampleType::UInt16; break;
  default: d.sampleType = terrain::SampleType::Float32; break;
  }
}

// The mosaic's frame, into `d`: the CRS and geotransform of the first input
// (`srs`, georeferenced when `referenced`) or the user's spacing, the frame
// origin and the source bounds.
Result<void> describeFrame(const Input& first, const OGRSpatialReference* srs, bool referenced, const MosaicGrid& grid,
                           const SourceOptions& options, terrain::Manifest& d) {
  if (referenced) {
    char* wkt = nullptr;
    srs->exportToWkt(&wkt);
    d.crsWkt = wkt != nullptr ? wkt : "";
    CPLFree(wkt);
    d.geoTransform = {grid.west, first.gt[1], 0.0, grid.north, 0.0, first.gt[5]};
    if (srs->IsGeographic() != 0) {
      d.frame = terrain::FrameKind::Geographic;
    } else if (srs->IsProjected() != 0) {
      d.frame = terrain::FrameKind::Projected;
      d.linearUnit = srs->GetLinearUnits();
    } else {
      return fail(first.path + ": CRS is neither geographic nor projected (expected lon/lat or a planar CRS)");
    }
    if (options.spacing > 0) {
      return fail(first.path + ": --spacing is for unreferenced rasters; this one is georeferenced");
    }
  } else {
    // A cut-short GeoTIFF loses its georeference tags first: say so, not "give --spacing".
    bool certain = false;
    const std::string damaged = damage(first, certain);
    if (certain || (!damaged.empty() && options.spacing <= 0)) {
      return fail(first.path + ": has no georeference" + damaged +
                  (certain ? "" : "; if it is whole and unreferenced, give --spacing (metres between samples)"));
    }
    if (options.spacing <= 0) {
      return fail(first.path + ": has no georeference; give --spacing (metres between samples), e.g. "
                               "--spacing 160 --height-scale 0.1 for the Puget Sound 1k heightmap");
    }
    d.frame = terrain::FrameKind::Unreferenced;
    d.spacing = options.spacing;
    d.geoTransform = {0.0, options.spacing, 0.0, 0.0, 0.0, -options.spacing};
  }
  d.frameOrigin = terrain::GeoFrame::centreOrigin(d.frame, d.geoTransform, d.width, d.height);
  const terrain::GeoFrame frame(d);
  const auto nw = frame.sourceXY(0, 0);
  const auto se = frame.sourceXY(d.width - 1, d.height - 1);
  d.sourceBounds = {nw[0], se[1], se[0], nw[1]};
  if (d.frame == terrain::FrameKind::Geographic && (d.sourceBounds[1] < -90.0 || d.sourceBounds[3] > 90.0)) {
    return fail(first.path + ": latitudes beyond +-90 degrees (bad geotransform)");
  }
  return {};
}

} // namespace

struct DemSource::State {
  std::vector<Input> inputs;
  terrain::Manifest description;
  int width = 0;
  int height = 0;
  bool mayHaveVoids = false;
  std::vector<std::string> warnings;
  mutable std::mutex gdal;

  // Reads samples [x0, x0+w) x [y0, y0+h) of input `in` (its own pixel
  // coordinates) as floats.
  Result<void> readWindow(const Input& in, int x0, int y0, int w, int h, float* out) const {
    CPLErr err = CE_None;
    std::string gdalMessage;
    {
      std::lock_guard lock(gdal);
      GdalErrors errors;
      err = in.band->RasterIO(GF_Read, x0, y0, w, h, out, w, h, GDT_Float32, 0, 0, nullptr);
      gdalMessage = GdalErrors::last();
    }
    if (err != CE_None) {
      return fail(in.path + ": cannot read samples " + std::to_string(x0) + ".." + std::to_string(x0 + w - 1) + " x " +
                  std::to_string(y0) + ".." + std::to_string(y0 + h - 1) + " (truncated or damaged file?)" +
                  gdalMessage);
    }
    return {};
  }

  // Reads the part of window (x0,y0,w,h) that input `in` covers, compositing
  // valid samples into raw/voids where no earlier input was valid.
  Result<void> readInto(const Input& in, int x0, int y0, int w, int h, float* raw, std::uint8_t* voids,
                        std::vector<float>& scratch) const {
    const int ix0 = std::max(x0, in.ox), iy0 = std::max(y0, in.oy);
    const int ix1 = std::min(x0 + w, in.ox + in.width), iy1 = std::min(y0 + h, in.oy + in.height);
    if (ix0 >= ix1 || iy0 >= iy1) {
      return {};
    }
    const int iw = ix1 - ix0, ih = iy1 - iy0;
    scratch.resize(std::size_t(iw) * ih);
    if (auto r = readWindow(in, ix0 - in.ox, iy0 - in.oy, iw, ih, scratch.data()); !r) {
      return r;
    }
    for (int r = 0; r < ih; ++r) {
      const float* src = scratch.data() + std::size_t(r) * iw;
      const std::size_t base = std::size_t(iy0 - y0 + r) * w + (ix0 - x0);
      for (int c = 0; c < iw; ++c) {
        const Input::Sample kind = in.classify(src[c]);
        if (kind == Input::Sample::Implausible) {
          return fail(in.implausible(src[c], ix0 - in.ox + c, iy0 - in.oy + r));
        }
        if (voids[base + c] != 0 && kind == Input::Sample::Valid) {
          raw[base + c] = src[c];
          voids[base + c] = 0;
        }
      }
    }
    return {};
  }

  // Overlaps must agree wherever both inputs are valid.
  Result<void> checkOverlaps() const {
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      for (std::size_t j = i + 1; j < inputs.size(); ++j) {
        if (auto r = checkOverlap(inputs[i], inputs[j]); !r) {
          return r;
        }
      }
    }
    return {};
  }

  // Inputs a and b agree wherever both are valid.
  Result<void> checkOverlap(const Input& a, const Input& b) const {
    const int x0 = std::max(a.ox, b.ox), y0 = std::max(a.oy, b.oy);
    const int x1 = std::min(a.ox + a.width, b.ox + b.width), y1 = std::min(a.oy + a.height, b.oy + b.height);
    if (x0 >= x1 || y0 >= y1) {
      return {};
    }
    const int w = x1 - x0, h = y1 - y0;
    // In strips of rows, so that large overlaps need little memory.
    const int rowsPerStrip = std::max(1, (1 << 22) / w);
    std::vector<float> ra, rb, scratch;
    std::vector<std::uint8_t> va, vb;
    std::size_t compared = 0, differ = 0;
    std::int64_t firstX = 0, firstY = 0;
    for (int sy = y0; sy < y1; sy += rowsPerStrip) {
      const int sh = std::min(rowsPerStrip, y1 - sy);
      ra.resize(std::size_t(w) * sh);
      rb.resize(ra.size());
      va.assign(ra.size(), 1);
      vb.assign(ra.size(), 1);
      if (auto r = readInto(a, x0, sy, w, sh, ra.data(), va.data(), scratch); !r) {
        return fail(r.error());
      }
      if (auto r = readInto(b, x0, sy, w, sh, rb.data(), vb.data(), scratch); !r) {
        return fail(r.error());
      }
      for (std::size_t k = 0; k < ra.size(); ++k) {
        if (va[k] == 0 && vb[k] == 0) {
          ++compared;
          if (ra[k] != rb[k] && differ++ == 0) {
            firstX = x0 + std::int64_t(k % std::size_t(w));
            firstY = sy + std::int64_t(k / std::size_t(w));
          }
        }
      }
    }
    if (differ > 0) {
      return fail(a.path + " and " + b.path + " overlap in " + std::to_string(w) + "x" + std::to_string(h) +
                  " samples and disagree at " + std::to_string(differ) + " of " + std::to_string(compared) +
                  " valid samples (first at mosaic sample " + std::to_string(firstX) + ", " + std::to_string(firstY) +
                  ")");
    }
    return {};
  }
};

DemSource::DemSource(std::unique_ptr<State> s) : state_(std::move(s)) {}
DemSource::DemSource(DemSource&&) noexcept = default;
DemSource& DemSource::operator=(DemSource&&) noexcept = default;
DemSource::~DemSource() = default;

int DemSource::width() const { return state_->width; }
int DemSource::height() const { return state_->height; }
const terrain::Manifest& DemSource::description() const { return state_->description; }
bool DemSource::mayHaveVoids() const { return state_->mayHaveVoids; }
const std::vector<std::string>& DemSource::warnings() const { return state_->warnings; }

Result<void> DemSource::read(int x0, int y0, int w, int h, float* raw, std::uint8_t* voids) const {
  const Input& only = state_->inputs.front();
  if (state_->inputs.size() == 1) {
    // One input: read straight into `raw`, no compositing.
    if (auto r = state_->readWindow(only, x0, y0, w, h, raw); !r) {
      return r;
    }
    const std::size_t n = std::size_t(w) * h;
    for (std::size_t i = 0; i < n; ++i) {
      const Input::Sample kind = only.classify(raw[i]);
      if (kind == Input::Sample::Implausible) {
        return fail(
            only.implausible(raw[i], x0 + std::int64_t(i % std::size_t(w)), y0 + std::int64_t(i / std::size_t(w))));
      }
      voids[i] = kind == Input::Sample::Void ? 1 : 0;
    }
    return {};
  }
  std::fill(voids, voids + std::size_t(w) * h, std::uint8_t{1});
  std::fill(raw, raw + std::size_t(w) * h, 0.0f);
  std::vector<float> scratch;
  for (const Input& in : state_->inputs) {
    auto r = state_->readInto(in, x0, y0, w, h, raw, voids, scratch);
    if (!r) {
      return r;
    }
  }
  return {};
}

Result<DemSource> DemSource::open(const std::vector<std::string>& paths, const SourceOptions& options) {
  GDALAllRegister();
  if (auto r = checkOptions(paths, options); !r) {
    return fail(r.error());
  }
  if (auto r = checkDistinct(paths); !r) {
    return fail(r.error());
  }
  auto s = std::make_unique<State>();
  for (const auto& path : paths) {
    auto in = openInput(path, options);
    if (!in) {
      return fail(in.error());
    }
    s->mayHaveVoids = s->mayHaveVoids || in->hasNodata || in->hasUserNodata || in->type == GDT_Int16 ||
                      in->type == GDT_Float32 || in->type == GDT_Float64;
    noteBands(*in, s->warnings);
    s->inputs.push_back(std::move(*in));
  }

  const Input& first = s->inputs.front();
  const OGRSpatialReference* firstSrs = first.ds->GetSpatialRef();
  const bool referenced = georeferenced(first, firstSrs);
  if (auto r = checkMosaic(s->inputs, firstSrs, referenced); !r) {
    return fail(r.error());
  }
  const auto grid = placeInputs(s->inputs);
  if (!grid) {
    return fail(grid.error());
  }
  const std::size_t warned = s->warnings.size();
  if (auto r = checkCoverage(s->inputs, grid->width, grid->height, options.refuseGaps, s->warnings); !r) {
    return fail(r.error());
  }
  s->mayHaveVoids = s->mayHaveVoids || s->warnings.size() > warned; // a gap is voids
  terrain::Manifest& d = s->description;
  if (auto r = setVerticalScale(s->inputs, options, d); !r) {
    return fail(r.error());
  }
  if (auto r = s->checkOverlaps(); !r) {
    return fail(r.error());
  }
  s->width = grid->width;
  s->height = grid->height;
  describeSources(s->inputs, *grid, d);
  if (auto r = describeFrame(first, firstSrs, referenced, *grid, options, d); !r) {
    return fail(r.error());
  }
  notePixelSize(first, d, s->warnings);
  return DemSource(std::move(s));
}

} // namespace datatools
