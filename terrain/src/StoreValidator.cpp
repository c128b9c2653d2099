#include <terrain/GeoFrame.h>
#include <terrain/StoreValidator.h>
#include <terrain/TileCodec.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <limits>
#include <sys/stat.h>
#include <unistd.h>
#include <utility>

namespace terrain {

namespace {

const char* fileKind(mode_t mode) {
  if (S_ISDIR(mode)) {
    return "a directory";
  }
  if (S_ISFIFO(mode)) {
    return "a FIFO";
  }
  if (S_ISCHR(mode) || S_ISBLK(mode)) {
    return "a device";
  }
  if (S_ISSOCK(mode)) {
    return "a socket";
  }
  return "not a plain file";
}

Result<void> checkRegular(const std::string& path, const struct stat& st, std::uint64_t maxBytes) {
  if (!S_ISREG(st.st_mode)) {
    return fail(path + ": not a regular file (" + fileKind(st.st_mode) + ")");
  }
  if (static_cast<std::uint64_t>(st.st_size) > maxBytes) {
    return fail(path + ": " + std::to_string(st.st_size) + " bytes, over the " + std::to_string(maxBytes) +
                " bytes a store can hold there");
  }
  return {};
}

struct FileDescriptor {
  explicit FileDescriptor(int descriptor) : fd(descriptor) {}
  int fd = -1;
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  ~FileDescriptor() {
    if (fd >= 0) {
      ::close(fd);
    }
  }
};

// What an entry of a store may hold, worked out once per index.
struct EntryLimits {
  explicit EntryLimits(const Manifest& m) : grid(m.grid()), sampleType(m.sampleType) {
    for (const Codec c : {Codec::None, Codec::Lz4, Codec::Zstd}) {
      maxTile[static_cast<std::size_t>(c)] = maxEncodedBytes(grid.tileSize + 1, grid.tileSize + 1, sampleType, c);
    }
    // Every tile at the largest worst case (checkManifestGrid bounds the count
    // to 2^32, a tile to 2^26 bytes: no overflow).
    const std::uint64_t largest = *std::max_element(maxTile.begin(), maxTile.end());
    maxPack = kPackHeaderBytes + static_cast<std::uint64_t>(grid.tileCount()) * largest;
  }
  TileGrid grid;
  SampleType sampleType;
  std::array<std::uint64_t, 3> maxTile{}; // by codec id
  std::uint64_t maxPack = 0;
};

// A number for a message: shortest useful form, never a 300-digit %f.
std::string shortNumber(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", v);
  return text;
}

// What is wrong with an entry, to follow its name ("entry 3 (tile 2/1/0)"); empty when nothing.
std::string entryProblem(const TileEntry& e, const EntryLimits& limits) {
  const TileGrid& g = limits.grid;
  if (!g.contains(e.key)) {
    return " is outside the store's grid of " + std::to_string(g.levels) + " levels";
  }
  if (e.codec != Codec::None && e.codec != Codec::Lz4 && e.codec != Codec::Zstd) {
    return " has unknown codec id " + std::to_string(static_cast<int>(e.codec));
  }
  const std::uint64_t maxTile = limits.maxTile[static_cast<std::size_t>(e.codec)];
  if (e.storedBytes > maxTile) {
    return ": stored size of " + std::to_string(e.storedBytes) + " bytes, over the " + std::to_string(maxTile) +
           " bytes a " + toString(e.codec) + " tile of " + std::to_string(g.tileSize + 1) + "^2 " +
           toString(limits.sampleType) + " samples can take";
  }
  // Bounds every offset + size sum that readers take.
  if (e.offset < kPackHeaderBytes || e.offset > limits.maxPack) {
    return ": offset " + std::to_string(e.offset) + " outside [" + std::to_string(kPackHeaderBytes) + ", " +
           std::to_string(limits.maxPack) + "], the bytes a pack of this grid can span";
  }
  // Culling and selection trust these: NaN bounds never cull, a NaN error never refines.
  if (!(std::isfinite(e.minHeight) && std::isfinite(e.maxHeight) && e.minHeight <= e.maxHeight)) {
    return ": heights " + shortNumber(e.minHeight) + " .. " + shortNumber(e.maxHeight) +
           " m (expected finite, min <= max)";
  }
  if (!(std::isfinite(e.error) && e.error >= 0)) {
    return ": error " + shortNumber(e.error) + " m (expected finite, >= 0)";
  }
  const auto samples = static_cast<std::uint64_t>(g.tileSize + 1) * static_cast<std::uint64_t>(g.tileSize + 1);
  if (e.filledVoids > samples) {
    return ": " + std::to_string(e.filledVoids) + " filled voids, more than the tile's " + std::to_string(samples) +
           " samples";
  }
  return {};
}

} // namespace

Result<std::vector<std::uint8_t>> readStoreFile(const std::string& path, std::uint64_t maxBytes) {
  // The type before the open: opening a FIFO would block until a writer comes.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return fail(path + ": cannot open (" + std::strerror(errno) + ")");
  }
  if (auto r = checkRegular(path, st, maxBytes); !r) {
    return fail(r.error());
  }
  // O_NONBLOCK: should the file be swapped for a FIFO since the stat, the
  // open does not wait; the fstat below then refuses it.
  const FileDescriptor file{::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK)};
  if (file.fd < 0) {
    return fail(path + ": cannot open (" + std::strerror(errno) + ")");
  }
  if (::fstat(file.fd, &st) != 0) {
    return fail(path + ": cannot stat (" + std::strerror(errno) + ")");
  }
  if (auto r = checkRegular(path, st, maxBytes); !r) {
    return fail(r.error());
  }
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(st.st_size));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t got = ::read(file.fd, bytes.data() + done, bytes.size() - done);
    if (got < 0 && errno == EINTR) {
      continue;
    }
    if (got < 0) {
      return fail(path + ": read error (" + std::strerror(errno) + ")");
    }
    if (got == 0) {
      return fail(path + ": ended at byte " + std::to_string(done) + " of " + std::to_string(bytes.size()) +
                  " (changed while read)");
    }
    done += static_cast<std::size_t>(got);
  }
  return bytes;
}

Result<void> checkManifestGrid(const Manifest& m, const std::string& where) {
  const TileGrid g = m.grid();
  if (g.tileCount() > std::int64_t{std::numeric_limits<std::uint32_t>::max()}) {
    return fail(where + ": a grid of " + std::to_string(g.tileCount()) + " tiles, more than " + kIndexFile +
                " can count (2^32 - 1 entries)");
  }
  if (std::cmp_not_equal(m.levelStats.size(), g.levels)) {
    return fail(where + ": level_stats has " + std::to_string(m.levelStats.size()) + " entries, expected " +
                std::to_string(g.levels) + " (one per level)");
  }
  for (int l = 0; l < g.levels; ++l) {
    const LevelStats& s = m.levelStats[static_cast<std::size_t>(l)];
    const std::string key = where + ": level_stats[" + std::to_string(l) + "].";
    auto pair = [](auto a, auto b) { return std::to_string(a) + "x" + std::to_string(b); };
    if (s.level != l) {
      return fail(key + "level is " + std::to_string(s.level) + ", expected " + std::to_string(l));
    }
    if (s.step != g.step(l)) {
      return fail(key + "step is " + std::to_string(s.step) + ", expected " + std::to_string(g.step(l)));
    }
    if (s.samplesX != g.samplesX(l) || s.samplesY != g.samplesY(l)) {
      return fail(key + "samples is " + pair(s.samplesX, s.samplesY) + ", expected " +
                  pair(g.samplesX(l), g.samplesY(l)) + " (the grid's at that level)");
    }
    if (s.tilesX != g.tilesX(l) || s.tilesY != g.tilesY(l)) {
      return fail(key + "tiles_xy is " + pair(s.tilesX, s.tilesY) + ", expected " + pair(g.tilesX(l), g.tilesY(l)) +
                  " (the grid's at that level)");
    }
    if (s.tiles != std::int64_t{g.tilesX(l)} * g.tilesY(l)) {
      return fail(key + "tiles is " + std::to_string(s.tiles) + ", expected " +
                  std::to_string(std::int64_t{g.tilesX(l)} * g.tilesY(l)) + " (every tile of the level)");
    }
  }
  return {};
}

Result<Manifest> readManifest(const std::string& directory) {
  const std::string path = directory + "/" + kManifestFile;
  auto bytes = readStoreFile(path, kMaxManifestBytes);
  if (!bytes) {
    return fail("store " + directory + ": " + bytes.error());
  }
  auto m = manifestFromJson(std::string(bytes->begin(), bytes->end()), path);
  if (!m) {
    return fail(m.error());
  }
  if (auto r = checkManifestGrid(*m, path); !r) {
    return fail(r.error());
  }
  if (auto r = checkManifestFrame(*m, path); !r) {
    return fail(r.error());
  }
  return m;
}

Result<void> checkManifestFrame(const Manifest& m, const std::string& where) {
  const auto& gt = m.geoTransform;
  const double determinant = gt[1] * gt[5] - gt[2] * gt[4];
  if (!std::isfinite(determinant) || determinant == 0) {
    return fail(where + ": geotransform has pixel sizes " + shortNumber(gt[1]) + ", " + shortNumber(gt[5]) +
                " and rotations " + shortNumber(gt[2]) + ", " + shortNumber(gt[4]) +
                " that collapse the samples (expected a non-zero, finite determinant)");
  }
  if (m.heightScale == 0) {
    return fail(where + ": height_scale is 0 (expected a non-zero number of metres per raw unit)");
  }
  if (m.frame == FrameKind::Projected && !(m.linearUnit > 0)) {
    return fail(where + ": linear_unit is " + shortNumber(m.linearUnit) + " (expected metres per CRS unit, > 0)");
  }
  if (m.frame == FrameKind::Unreferenced && !(m.spacing > 0 && m.spacing <= 1e6)) {
    return fail(where + ": spacing is " + shortNumber(m.spacing) + " (expected metres between samples in (0, 1e6])");
  }
  const GeoFrame frame(m);
  const double lastCol = m.width - 1, lastRow = m.height - 1;
  if (m.frame == FrameKind::Geographic) {
    auto geographic = [](double lat, double lon) { return std::abs(lat) <= 90 && std::abs(lon) <= 540; };
    if (!geographic(m.frameOrigin[0], m.frameOrigin[1])) {
      return fail(where + ": frame_origin is at latitude " + shortNumber(m.frameOrigin[0]) + ", longitude " +
                  shortNumber(m.frameOrigin[1]) + " (expected latitude in [-90, 90], longitude in [-540, 540])");
    }
    for (const auto& [col, row] : {std::array<double, 2>{0, 0}, {lastCol, 0}, {0, lastRow}, {lastCol, lastRow}}) {
      const auto [lon, lat] = frame.sourceXY(col, row);
      if (!geographic(lat, lon)) {
        return fail(where + ": geotransform places sample " + std::to_string(std::lround(col)) + ", " +
                    std::to_string(std::lround(row)) + " at latitude " + shortNumber(lat) + ", longitude " +
                    shortNumber(lon) + " (expected latitude in [-90, 90], longitude in [-540, 540])");
      }
    }
  }
  if ((m.frame == FrameKind::Unreferenced) != m.crsWkt.empty()) {
    return fail(where + ": frame is " + toString(m.frame) + (m.crsWkt.empty() ? " without a" : " with a") +
                " crs_wkt (expected a CRS exactly for geographic and projected frames)");
  }
  const auto& b = m.metricBounds;
  if (!(b[0] <= b[3] && b[1] <= b[4] && b[2] <= b[5])) {
    return fail(where + ": metric_bounds is not min x, y, z then max x, y, z in order");
  }
  constexpr double kMaxHeight = 1e5, kMaxDistance = 1e9; // metres
  for (const LevelStats& s : m.levelStats) {
    if (!(s.minHeight <= s.maxHeight && std::abs(s.minHeight) <= kMaxHeight && std::abs(s.maxHeight) <= kMaxHeight)) {
      return fail(where + ": level_stats[" + std::to_string(s.level) + "] heights " + shortNumber(s.minHeight) +
                  " .. " + shortNumber(s.maxHeight) + " m (expected min <= max, within +-100 km)");
    }
  }
  for (const auto& [col, row] : {std::array<double, 2>{0, 0}, {lastCol, 0}, {0, lastRow}, {lastCol, lastRow}}) {
    const auto p = frame.toMetric(col, row, 0);
    if (!(std::abs(p[0]) <= kMaxDistance && std::abs(p[1]) <= kMaxDistance && std::abs(p[2]) <= kMaxDistance)) {
      return fail(where + ": geotransform and frame_origin place sample " + std::to_string(std::lround(col)) + ", " +
                  std::to_string(std::lround(row)) + " at " + shortNumber(p[0]) + ", " + shortNumber(p[1]) + ", " +
                  shortNumber(p[2]) + " m (expected finite, within 1e9 m of the origin)");
    }
  }
  // The bounds the geotransform gives (as the tiler wrote them), to a millionth of a sample.
  const auto nw = frame.sourceXY(0, 0);
  const auto se = frame.sourceXY(lastCol, lastRow);
  const std::array<double, 4> implied{nw[0], se[1], se[0], nw[1]};
  const double tolerance = 1e-6 * std::max(std::abs(gt[1]), std::abs(gt[5]));
  for (std::size_t k = 0; k < 4; ++k) {
    if (!(std::abs(m.sourceBounds[k] - implied[k]) <= tolerance)) {
      return fail(where + ": source_bounds " + shortNumber(m.sourceBounds[0]) + ", " + shortNumber(m.sourceBounds[1]) +
                  ", " + shortNumber(m.sourceBounds[2]) + ", " + shortNumber(m.sourceBounds[3]) +
                  " (west, south, east, north) disagree with the geotransform's " + shortNumber(implied[0]) + ", " +
                  shortNumber(implied[1]) + ", " + shortNumber(implied[2]) + ", " + shortNumber(implied[3]));
    }
  }
  return {};
}

Result<void> checkEntry(const TileEntry& e, const Manifest& m, const std::string& where) {
  const std::string problem = entryProblem(e, EntryLimits(m));
  if (!problem.empty()) {
    return fail(where + problem);
  }
  return {};
}

Result<std::vector<TileEntry>> readIndex(const std::string& directory, const Manifest& m) {
  const std::string path = directory + "/" + kIndexFile;
  const auto tiles = static_cast<std::uint64_t>(m.grid().tileCount());
  const std::uint64_t expected = kIndexHeaderBytes + tiles * kIndexEntryBytes;
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) && static_cast<std::uint64_t>(st.st_size) != expected) {
    return fail(path + ": " + std::to_string(st.st_size) + " bytes, expected " + std::to_string(expected) +
                " (a header and " + std::to_string(tiles) + " entries of " + std::to_string(kIndexEntryBytes) +
                " bytes, one per tile of the grid)");
  }
  auto bytes = readStoreFile(path, expected);
  if (!bytes) {
    return fail("store " + directory + ": " + bytes.error());
  }
  auto entries = decodeIndex(*bytes, path);
  if (!entries) {
    return fail(entries.error());
  }
  if (entries->size() != tiles) {
    return fail(path + ": " + std::to_string(entries->size()) + " entries, the grid has " + std::to_string(tiles) +
                " tiles (incomplete store or damaged manifest)");
  }
  const EntryLimits limits(m);
  for (std::size_t i = 0; i < entries->size(); ++i) {
    const TileEntry& e = (*entries)[i];
    if (const std::string problem = entryProblem(e, limits); !problem.empty()) {
      return fail(path + ": entry " + std::to_string(i) + " (tile " + e.key.str() + ")" + problem);
    }
  }
  return entries;
}

} // namespace terrain
