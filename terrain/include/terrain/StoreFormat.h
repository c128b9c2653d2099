#pragma once
// The on-disk format of a tile store (doc/tile-store.md is the reference).
//
//   <store>/manifest.json  what the store is: source, CRS, frame, grid, levels
//   <store>/tiles.idx      fixed-size binary entries, one per tile
//   <store>/tiles.pack     tile payloads, packed contiguously: one tile is one read
//
// Everything little-endian. The structs here are plain data shared by the
// writer (data-tools) and the reader (TileStore).

#include <terrain/Result.h>
#include <terrain/TileGrid.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace terrain {

// Version 2 adds per-quadrant errors to the index; version 1 stores are read
// with every quadrant at the tile's error.
inline constexpr int kFormatVersion = 2;
inline constexpr int kOldestReadableVersion = 1;
inline constexpr bool readableVersion(long long v) { return v >= kOldestReadableVersion && v <= kFormatVersion; }
// "<what> version <v>, this build reads versions 1 to 2": the error for an unreadable version.
std::string unreadableVersion(const std::string& what, long long version);
inline constexpr const char* kManifestFile = "manifest.json";
inline constexpr const char* kIndexFile = "tiles.idx";
inline constexpr const char* kPackFile = "tiles.pack";
inline constexpr std::array<char, 8> kIndexMagic = {'P', 'T', 'I', 'D', 'X', '\r', '\n', '\x1a'};
inline constexpr std::array<char, 8> kPackMagic = {'P', 'T', 'P', 'A', 'C', 'K', '\n', '\x1a'};
inline constexpr std::size_t kIndexHeaderBytes = 24; // magic, version, count, entry size, crc
inline constexpr std::size_t kIndexEntryBytes = 48;
inline constexpr std::size_t kPackHeaderBytes = 16; // magic, version, reserved

// How raw samples are stored; height in metres = raw * heightScale + heightOffset.
enum class SampleType : std::uint8_t { Int16 = 1, UInt16 = 2, Float32 = 3 };
// Compression of a tile payload (after the sample filter, see TileCodec.h).
enum class Codec : std::uint8_t { None = 0, Lz4 = 1, Zstd = 2 };

std::string toString(SampleType t);
std::string toString(Codec c);
Result<SampleType> parseSampleType(const std::string& s);
Result<Codec> parseCodec(const std::string& s);
std::size_t sampleBytes(SampleType t);

// How a sample maps to metric coordinates (see GeoFrame.h).
enum class FrameKind : std::uint8_t {
  Geographic,   // lon/lat source; local east-north-up frame at the dataset centre (WGS84)
  Projected,    // planar CRS; x/y relative to the dataset centre, in metres
  Unreferenced, // no georeference; user-given spacing, x east, y north
};
std::string toString(FrameKind k);
Result<FrameKind> parseFrameKind(const std::string& s);

// One input file the store was made from (manifest.json's `sources`).
struct SourceFile {
  std::string path;
  std::uint64_t bytes = 0;
  int width = 0;
  int height = 0;
};

// One level's figures (manifest.json's `level_stats`).
struct LevelStats {
  int level = 0;
  std::int64_t step = 1;     // leaf samples per sample of this level
  std::int64_t samplesX = 0; // samples covering the data
  std::int64_t samplesY = 0;
  int tilesX = 0;
  int tilesY = 0;
  std::int64_t tiles = 0; // tiles stored
  std::uint64_t storedBytes = 0;
  float minHeight = 0; // metres
  float maxHeight = 0;
  float maxError = 0; // largest geometric error of a tile of this level, metres
  double spacing = 0; // approximate metres between samples at the centre
};

// What manifest.json holds (doc/tile-store.md describes every field).
struct Manifest {
  int version = kFormatVersion;
  std::string generator; // tool and version that wrote the store
  std::string created;   // UTC, ISO 8601
  std::vector<SourceFile> sources;
  std::string crsWkt;                        // empty when unreferenced
  std::array<double, 6> geoTransform{};      // GDAL convention: pixel (0,0) corner
  std::string registration = "pixel-center"; // sample (i,j) sits at the centre of pixel (i,j)
  FrameKind frame = FrameKind::Unreferenced;
  std::array<double, 3> frameOrigin{}; // Geographic: lat, lon, h of the ENU origin; else centre x, y, 0
  double spacing = 0;                  // Unreferenced: metres between samples
  double linearUnit = 1;               // Projected: metres per CRS unit
  std::string verticalUnits = "metre";
  double heightScale = 1; // metres per raw unit
  double heightOffset = 0;
  SampleType sampleType = SampleType::Int16;
  Codec codec = Codec::Zstd;
  int width = 0; // leaf samples
  int height = 0;
  int tileSize = 256;
  int levels = 1;
  std::uint64_t filledVoids = 0;
  // Bounds of the sample centres: geographic (lon/lat) or CRS units, and metric frame.
  std::array<double, 4> sourceBounds{}; // west, south, east, north
  std::array<double, 6> metricBounds{}; // min x, y, z, max x, y, z
  std::vector<LevelStats> levelStats;

  TileGrid grid() const { return TileGrid{tileSize, levels, width, height}; }
};

std::string manifestToJson(const Manifest& m);
// `where` names the file in error messages.
Result<Manifest> manifestFromJson(const std::string& text, const std::string& where);

// One tile's index entry.
struct TileEntry {
  TileKey key;
  Codec codec = Codec::Zstd;
  std::uint64_t offset = 0; // byte offset in tiles.pack
  std::uint32_t storedBytes = 0;
  std::uint32_t checksum = 0; // CRC-32 of the decoded raw samples (little-endian)
  float minHeight = 0;        // metres, over the tile's data samples
  float maxHeight = 0;
  float error = 0; // geometric error bound, metres
  std::uint32_t filledVoids = 0;
  // The error over each quadrant (the area of child q, TileKey::child order),
  // in 255ths of `error`, rounded up: also a bound, and a tighter one where
  // part of the tile is smoother than the rest.
  std::array<std::uint8_t, 4> quadrantError{255, 255, 255, 255};
  double quadrantErrorMetres(int q) const { return double(error) * quadrantError[std::size_t(q)] / 255.0; }
};

// The smallest code k with error * k / 255 >= quadrantError (metres; at most `error`).
std::uint8_t quadrantErrorCode(double quadrantError, float error);

void encodeIndex(const std::vector<TileEntry>& entries, std::vector<std::uint8_t>& out);
Result<std::vector<TileEntry>> decodeIndex(const std::vector<std::uint8_t>& bytes, const std::string& where);
std::vector<std::uint8_t> packHeader();

std::uint32_t crc32(const void* data, std::size_t bytes, std::uint32_t crc = 0);

} // namespace terrain
