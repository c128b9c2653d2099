#include <datatools/StoreTools.h>

#include "Parallel.h"

#include <terrain/GeoFrame.h>
#include <terrain/Process.h>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <thread>
#include <unistd.h>

namespace datatools {

using terrain::fail;
using terrain::Result;
using terrain::Tile;
using terrain::TileKey;
using terrain::TileStore;

namespace {

std::string format(const char* fmt, auto... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}

std::string humanBytes(double b) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  int u = 0;
  while (b >= 1024 && u < 4) {
    b /= 1024;
    ++u;
  }
  return format("%.1f %s", b, units[u]);
}

Result<void> checkLevel(const TileStore& store, int level) {
  if (level < 0 || level >= store.grid().levels) {
    return fail("store " + store.path() + ": no level " + std::to_string(level) + " (levels 0.." +
                std::to_string(store.grid().levels - 1) + ")");
  }
  return {};
}

// What verifyStore found, filled from its threads: every problem counted,
// the first 20 kept.
struct VerifyLog {
  VerifyReport report;
  std::mutex mutex; // guards report; serialises the progress calls too

  void problem(const std::string& what) {
    std::lock_guard lock(mutex);
    ++report.failures;
    if (report.problems.size() < 20) {
      report.problems.push_back(what);
    }
  }
};

// Index entries inside the pack, not overlapping, and covering it: no byte
// after the header belongs to no tile (bytes appended past the last tile, or
// a gap, mean the pack is not the one the index was written for). `where`
// names the store for the problems, "store PATH, tile ".
void checkSpans(const TileStore& store, const std::string& where, VerifyLog& log) {
  const auto& entries = store.entries();
  std::vector<std::pair<std::uint64_t, std::size_t>> spans;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    spans.emplace_back(entries[i].offset, i);
  }
  std::sort(spans.begin(), spans.end());
  std::uint64_t covered = terrain::kPackHeaderBytes; // every byte before this one belongs to a tile or the header
  for (std::size_t k = 0; k < spans.size(); ++k) {
    const auto& e = entries[spans[k].second];
    if (e.offset + e.storedBytes > store.packBytes()) {
      log.problem(where + e.key.str() + ": payload ends at byte " + std::to_string(e.offset + e.storedBytes) +
                  ", past the end of the pack (" + std::to_string(store.packBytes()) + " bytes): truncated pack");
    }
    if (k + 1 < spans.size() && e.offset + e.storedBytes > spans[k + 1].first) {
      log.problem(where + e.key.str() + ": payload overlaps tile " + entries[spans[k + 1].second].key.str());
    }
    if (e.offset > covered) {
      log.problem(where + e.key.str() + ": pack bytes " + std::to_string(covered) + ".." +
                  std::to_string(e.offset - 1) + " before its payload belong to no tile");
    }
    covered = std::max(covered, e.offset + e.storedBytes);
  }
  if (store.packBytes() > covered) {
    log.problem(where.substr(0, where.size() - std::string(", tile ").size()) + ": tiles.pack holds " +
                std::to_string(store.packBytes() - covered) + " bytes after the last tile's payload (it ends at byte " +
                std::to_string(covered) + " of " + std::to_string(store.packBytes()) +
                "): bytes appended, or a pack the index was not written for");
  }
}

// The manifest against its tiles: the codec every entry says, the filled
// voids the leaf tiles count (each at most once, borders shared), and a CRS
// GDAL reads as the frame says. `store` names the store for the problems.
void checkManifestAgainstTiles(const TileStore& store, const std::string& name, VerifyLog& log) {
  const terrain::Manifest& m = store.manifest();
  std::int64_t otherCodec = 0;
  std::string example;
  std::uint64_t leafVoids = 0, mostInALeaf = 0;
  const int leaf = store.grid().leafLevel();
  for (const auto& e : store.entries()) {
    if (e.codec != m.codec && otherCodec++ == 0) {
      example = e.key.str() + " is " + toString(e.codec);
    }
    if (e.key.level == leaf) {
      leafVoids += e.filledVoids;
      mostInALeaf = std::max<std::uint64_t>(mostInALeaf, e.filledVoids);
    }
  }
  const std::string manifest = name + "/" + terrain::kManifestFile;
  if (otherCodec > 0) {
    log.problem(manifest + ": codec is " + toString(m.codec) + " but " + std::to_string(otherCodec) +
                " tiles are stored otherwise (" + example + ")");
  }
  const auto samples = static_cast<std::uint64_t>(m.width) * static_cast<std::uint64_t>(m.height);
  if (m.filledVoids > samples || m.filledVoids > leafVoids || m.filledVoids < mostInALeaf) {
    log.problem(manifest + ": filled_voids is " + std::to_string(m.filledVoids) + ", the leaf tiles count " +
                std::to_string(leafVoids) + " (borders counted twice, at most " + std::to_string(mostInALeaf) +
                " in one) of " + std::to_string(samples) + " samples");
  }
  if (auto r = checkStoreCrs(m, manifest); !r) {
    log.problem(r.error());
  }
}

// Samples within [min, max]: false, with the first sample outside reported,
// where they are not. `name` names the tile for the problems.
bool checkHeights(const TileStore& store, const terrain::TileEntry& e, const Tile& tile, const std::string& name,
                  VerifyLog& log) {
  for (int j = 0; j < tile.validY; ++j) {
    for (int c = 0; c < tile.validX; ++c) {
      const auto h = static_cast<float>(store.toMetres(tile.rawAt(c, j)));
      if (h < e.minHeight || h > e.maxHeight) {
        log.problem(name + format(": sample (%d,%d) = %.2f m lies outside the tile's [%.2f, %.2f]", c, j, h,
                                  e.minHeight, e.maxHeight));
        return false;
      }
    }
  }
  return true;
}

// Neighbours (east and south) share borders.
void checkNeighbours(const TileStore& store, const terrain::TileEntry& e, const Tile& tile, const std::string& name,
                     VerifyLog& log) {
  const auto& grid = store.grid();
  const int T = grid.tileSize;
  for (const TileKey& n : {TileKey{e.key.level, e.key.x + 1, e.key.y}, TileKey{e.key.level, e.key.x, e.key.y + 1}}) {
    if (!grid.contains(n)) {
      continue;
    }
    auto other = store.read(n);
    if (!other) {
      continue; // reported when that tile is checked
    }
    const bool east = n.x != e.key.x;
    for (int k = 0; k <= T; ++k) {
      const float a = east ? tile.rawAt(T, k) : tile.rawAt(k, T);
      const float b = east ? other->rawAt(0, k) : other->rawAt(k, 0);
      if (a != b) {
        log.problem(name + ": border sample " + std::to_string(k) + " differs from neighbour " + n.str());
        break;
      }
    }
  }
}

// Children: error, heights and decimated samples.
void checkChildren(const TileStore& store, const terrain::TileEntry& e, const Tile& tile, const std::string& name,
                   VerifyLog& log) {
  const int T = store.grid().tileSize;
  for (int c = 0; c < 4; ++c) {
    const TileKey ck = e.key.child(c);
    const terrain::TileEntry* ce = store.find(ck);
    if (ce == nullptr) {
      continue;
    }
    if (ce->error > e.error) {
      log.problem(name + format(": error %.3f m is below child %s's %.3f m", e.error, ck.str().c_str(), ce->error));
    }
    if (double(ce->error) > e.quadrantErrorMetres(c)) {
      log.problem(name + format(": quadrant %d error %.3f m is below child %s's %.3f m", c, e.quadrantErrorMetres(c),
                                ck.str().c_str(), ce->error));
    }
    if (ce->minHeight < e.minHeight || ce->maxHeight > e.maxHeight) {
      log.problem(name + format(": heights [%.2f, %.2f] do not hold child %s's [%.2f, %.2f]", e.minHeight, e.maxHeight,
                                ck.str().c_str(), ce->minHeight, ce->maxHeight));
    }
    auto child = store.read(ck);
    if (!child) {
      continue;
    }
    const int ox = (c & 1) * T / 2, oy = (c >> 1) * T / 2;
    bool same = true;
    for (int j = 0; j <= T / 2 && same; ++j) {
      for (int k = 0; k <= T / 2 && same; ++k) {
        if (2 * j < child->validY && 2 * k < child->validX) {
          same = tile.rawAt(ox + k, oy + j) == child->rawAt(2 * k, 2 * j);
        }
      }
    }
    if (!same) {
      log.problem(name + ": samples are not child " + ck.str() + "'s even samples");
    }
  }
}

// Reads tile `e` and checks it against its entry, its neighbours and its
// children; false where its checks stopped early (unreadable, or a sample
// outside its range).
bool checkTile(const TileStore& store, const terrain::TileEntry& e, const std::string& where, VerifyLog& log) {
  const auto& grid = store.grid();
  const std::string name = where + e.key.str();
  auto tile = store.read(e.key);
  if (!tile) {
    log.problem(tile.error());
    return false;
  }
  if (!checkHeights(store, e, *tile, name, log)) {
    return false;
  }
  if (e.key.level == grid.leafLevel() && e.error != 0) {
    log.problem(name + format(": leaf tile with error %.3f m (expected 0)", e.error));
  }
  if (const auto data = static_cast<std::uint32_t>(tile->validX * tile->validY); e.filledVoids > data) {
    log.problem(name + format(": %u filled voids, more than its %u data samples", e.filledVoids, data));
  }
  checkNeighbours(store, e, *tile, name, log);
  if (e.key.level < grid.leafLevel()) {
    checkChildren(store, e, *tile, name, log);
  }
  return true;
}

} // namespace

Result<void> checkStoreCrs(const terrain::Manifest& m, const std::string& where) {
  if (m.crsWkt.empty()) {
    return {}; // unreferenced: the manifest check holds the frame to it
  }
  OGRSpatialReference srs;
  CPLErrorReset();
  CPLPushErrorHandler(CPLQuietErrorHandler);
  const OGRErr err = srs.importFromWkt(m.crsWkt.c_str());
  CPLPopErrorHandler();
  if (err != OGRERR_NONE || srs.Validate() == OGRERR_CORRUPT_DATA) {
    const char* gdal = CPLGetLastErrorMsg();
    return fail(where + ": crs_wkt is not a CRS GDAL can read" +
                (gdal != nullptr && *gdal != 0 ? std::string(" (GDAL: ") + gdal + ")" : std::string()) +
                ": it begins '" + m.crsWkt.substr(0, 40) + "'");
  }
  const bool geographic = srs.IsGeographic() != 0, projected = srs.IsProjected() != 0;
  if ((m.frame == terrain::FrameKind::Geographic) != geographic ||
      (m.frame == terrain::FrameKind::Projected) != projected) {
    return fail(where + ": frame is " + toString(m.frame) + " but crs_wkt is a " +
                (geographic  ? std::string("geographic")
                 : projected ? std::string("projected")
                             : std::string("neither geographic nor projected")) +
                " CRS (" + (srs.GetName() != nullptr ? srs.GetName() : "unnamed") + ")");
  }
  if (projected && std::abs(srs.GetLinearUnits() - m.linearUnit) > 1e-9 * std::abs(m.linearUnit)) {
    return fail(where + ": linear_unit is " + format("%.9g", m.linearUnit) + " m but the CRS's unit is " +
                format("%.9g", srs.GetLinearUnits()) + " m");
  }
  return {};
}

std::string describeStore(const TileStore& store) {
  const terrain::Manifest& m = store.manifest();
  std::ostringstream o;
  o << "store      " << store.path() << "\n";
  o << "format     version " << m.version << ", written by " << m.generator << " at " << m.created << "\n";
  for (const auto& s : m.sources) {
    o << "source     " << s.path << " (" << s.width << "x" << s.height << ", " << humanBytes(double(s.bytes)) << ")\n";
  }
  o << "raster     " << m.width << "x" << m.height << " samples, " << toString(m.sampleType) << ", height = raw * "
    << m.heightScale << " + " << m.heightOffset << " " << m.verticalUnits << ", " << m.filledVoids << " voids filled\n";
  o << "frame      " << toString(m.frame);
  if (m.frame == terrain::FrameKind::Geographic) {
    o << format(" (ENU origin lat %.6f, lon %.6f)", m.frameOrigin[0], m.frameOrigin[1]);
  } else if (m.frame == terrain::FrameKind::Unreferenced) {
    o << " (spacing " << m.spacing << " m)";
  }
  o << "\n";
  o << format("bounds     west %.6f south %.6f east %.6f north %.6f\n", m.sourceBounds[0], m.sourceBounds[1],
              m.sourceBounds[2], m.sourceBounds[3]);
  o << format("metric     x %.1f..%.1f  y %.1f..%.1f  z %.1f..%.1f m\n", m.metricBounds[0], m.metricBounds[3],
              m.metricBounds[1], m.metricBounds[4], m.metricBounds[2], m.metricBounds[5]);
  o << "tiles      " << m.tileSize << " cells (" << m.tileSize + 1 << "^2 samples), " << m.levels << " levels, "
    << store.entries().size() << " tiles, codec " << toString(m.codec) << ", pack "
    << humanBytes(double(store.packBytes())) << "\n\n";
  o << format("%5s %6s %13s %9s %7s %11s %10s %10s %11s\n", "level", "step", "samples", "tiles", "stored", "spacing_m",
              "min_m", "max_m", "max_error_m");
  for (const auto& l : m.levelStats) {
    o << format("%5d %6lld %6lldx%-6lld %9lld %7s %11.1f %10.1f %10.1f %11.2f\n", l.level, (long long)l.step,
                (long long)l.samplesX, (long long)l.samplesY, (long long)l.tiles,
                humanBytes(double(l.storedBytes)).c_str(), l.spacing, l.minHeight, l.maxHeight, l.maxError);
  }
  const double raw =
      double(store.entries().size()) * (m.tileSize + 1) * (m.tileSize + 1) * double(terrain::sampleBytes(m.sampleType));
  o << format("\ncompression ratio %.2f (raw tiles %s)\n", raw / std::max(1.0, double(store.packBytes())),
              humanBytes(raw).c_str());
  return o.str();
}

VerifyReport verifyStore(const TileStore& store, int threads, const Progress& progress) {
  VerifyLog log;
  const auto& entries = store.entries();
  const std::string where = "store " + store.path() + ", tile ";
  checkSpans(store, where, log);
  checkManifestAgainstTiles(store, store.path(), log);
  std::atomic<std::size_t> done{0};
  parallelFor(entries.size(), threads, [&](std::size_t i) {
    if (!checkTile(store, entries[i], where, log)) {
      return;
    }
    const std::size_t n = ++done;
    if (progress && n % 64 == 0) {
      std::lock_guard lock(log.mutex);
      progress(double(n) / double(entries.size()), "verify");
    }
  });
  if (progress) {
    progress(1.0, "verify");
  }
  log.report.tilesChecked = static_cast<std::int64_t>(entries.size());
  return std::move(log.report);
}

int overviewLevel(const TileStore& store, int maxSide) {
  const auto& g = store.grid();
  int level = 0;
  for (int l = 0; l < g.levels; ++l) {
    if (std::max(g.samplesX(l), g.samplesY(l)) <= maxSide) {
      level = l;
    }
  }
  return level;
}

std::array<double, 6> levelGeoTransform(const terrain::Manifest& m, std::int64_t step) {
  // Sample i of the level sits on leaf sample i*step: scale the pixel size
  // about the centre of leaf pixel 0.
  const auto& gt = m.geoTransform;
  const double s = double(step);
  return {gt[0] + 0.5 * gt[1] * (1 - s), gt[1] * s, 0, gt[3] + 0.5 * gt[5] * (1 - s), 0, gt[5] * s};
}

Result<HeightGrid> levelHeights(const TileStore& store, int level) {
  const auto& g = store.grid();
  if (auto r = checkLevel(store, level); !r) {
    return fail(r.error());
  }
  HeightGrid out;
  out.width = static_cast<int>(g.samplesX(level));
  out.height = static_cast<int>(g.samplesY(level));
  const auto spacing = terrain::GeoFrame(store.manifest()).sampleSpacing(0.5 * (g.width - 1), 0.5 * (g.height - 1));
  out.spacingX = spacing[0] * double(g.step(level));
  out.spacingY = spacing[1] * double(g.step(level));
  out.geoTransform = levelGeoTransform(store.manifest(), g.step(level));
  out.crsWkt = store.manifest().crsWkt;
  out.heights.assign(std::size_t(out.width) * out.height, 0.0f);
  const int T = g.tileSize;
  for (int ty = 0; ty < g.tilesY(level); ++ty) {
    for (int tx = 0; tx < g.tilesX(level); ++tx) {
      auto tile = store.read({level, tx, ty});
      if (!tile) {
        return fail(tile.error());
      }
      for (int j = 0; j < tile->validY; ++j) {
        for (int i = 0; i < tile->validX; ++i) {
          out.heights[std::size_t(ty * T + j) * out.width + tx * T + i] =
              static_cast<float>(store.toMetres(tile->rawAt(i, j)));
        }
      }
    }
  }
  return out;
}

Result<void> exportLevel(const TileStore& store, int level, const std::string& path, bool force,
                         const Progress& progress) {
  GDALAllRegister();
  const auto& g = store.grid();
  const auto& m = store.manifest();
  if (auto r = checkLevel(store, level); !r) {
    return r;
  }
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !force) {
    return fail(path + ": already exists (use --force to replace it)");
  }
  // A GeoTIFF without the CRS would place the heights nowhere.
  if (auto r = checkStoreCrs(m, store.path() + "/" + terrain::kManifestFile); !r) {
    return fail(r.error() + "; cannot export " + path + " without it");
  }
  const int w = static_cast<int>(g.samplesX(level)), h = static_cast<int>(g.samplesY(level));
  const GDALDataType type = m.sampleType == terrain::SampleType::Int16    ? GDT_Int16
                            : m.sampleType == terrain::SampleType::UInt16 ? GDT_UInt16
                                                                          : GDT_Float32;
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (driver == nullptr) {
    return fail("GDAL has no GTiff driver");
  }
  // Removed on an error, an exception or a signal; kept once renamed.
  terrain::PartialFile partial(path + ".partial-" + std::to_string(::getpid()) + ".tif");
  const std::string& temp = partial.path();
  const char* options[] = {"TILED=YES", "COMPRESS=DEFLATE", "PREDICTOR=2", "BIGTIFF=IF_SAFER", nullptr};
  CPLErrorReset();
  std::unique_ptr<GDALDataset> ds(driver->Create(temp.c_str(), w, h, 1, type, const_cast<char**>(options)));
  if (!ds) {
    return fail(path + ": cannot create GeoTIFF (" + CPLGetLastErrorMsg() + ")");
  }
  auto cleanup = [&](const std::string& why) -> Result<void> {
    ds.reset(); // closed before the partial file is removed
    return fail(why);
  };
  std::array<double, 6> levelGt = levelGeoTransform(m, g.step(level));
  ds->SetGeoTransform(levelGt.data());
  if (!m.crsWkt.empty()) {
    OGRSpatialReference srs;
    srs.importFromWkt(m.crsWkt.c_str()); // read before the file was made (checkStoreCrs)
    ds->SetSpatialRef(&srs);
  }
  GDALRasterBand* band = ds->GetRasterBand(1);
  if (m.heightScale != 1.0 || m.heightOffset != 0.0) {
    band->SetScale(m.heightScale);
    band->SetOffset(m.heightOffset);
  }
  band->SetUnitType("m");
  const int T = g.tileSize;
  const int total = g.tilesX(level) * g.tilesY(level);
  int done = 0;
  for (int ty = 0; ty < g.tilesY(level); ++ty) {
    for (int tx = 0; tx < g.tilesX(level); ++tx) {
      auto tile = store.read({level, tx, ty});
      if (!tile) {
        return cleanup(tile.error());
      }
      const int x0 = tx * T, y0 = ty * T;
      const int cw = std::min(tile->validX, w - x0), ch = std::min(tile->validY, h - y0);
      if (band->RasterIO(GF_Write, x0, y0, cw, ch, tile->raw.data(), cw, ch, GDT_Float32, sizeof(float),
                         GSpacing(sizeof(float)) * tile->size, nullptr) != CE_None) {
        return cleanup(path + ": write failed (" + CPLGetLastErrorMsg() + ")");
      }
      if (progress && (++done % 16 == 0 || done == total)) {
        progress(double(done) / total, "export");
      }
    }
  }
  CPLErrorReset();
  ds->FlushCache();
  ds.reset();
  if (CPLGetLastErrorType() >= CE_Failure) {
    return cleanup(path + ": cannot finish GeoTIFF (" + CPLGetLastErrorMsg() + ")");
  }
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    return fail(path + ": cannot rename into place (" + ec.message() + ")");
  }
  partial.keep();
  return {};
}

} // namespace datatools
