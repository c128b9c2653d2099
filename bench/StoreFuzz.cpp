#include "StoreFuzz.h"

#include <terrain/CameraPath.h>
#include <terrain/GeoFrame.h>
#include <terrain/StoreValidator.h>
#include <terrain/TileCodec.h>
#include <terrain/TileGrid.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <string>

namespace parterra::bench {

using terrain::Codec;
using terrain::Manifest;
using terrain::SampleType;
using terrain::TileEntry;

namespace {

constexpr std::array<std::string_view, storeTargetCount> kNames{"tile", "index", "manifest", "keyframes"};
constexpr std::size_t kTileHeaderBytes = 8;
constexpr int kMaxTileSide = 72;

// Reports a broken invariant with the input (text as text, else the first
// bytes in hex), then aborts.
[[noreturn]] void broken(StoreTarget t, std::span<const std::byte> body, const std::string& what) {
  std::fprintf(stderr, "%s, %zu bytes: %s\ninput:\n", std::string(storeTargetName(t)).c_str(), body.size(),
               what.c_str());
  if (t == StoreTarget::manifest || t == StoreTarget::keyframes) {
    std::fwrite(body.data(), 1, std::min<std::size_t>(body.size(), 8192), stderr);
  } else {
    for (std::size_t i = 0; i < std::min<std::size_t>(body.size(), 256); ++i) {
      std::fprintf(stderr, "%02x%s", unsigned(body[i]), i % 32 == 31 ? "\n" : " ");
    }
  }
  std::fprintf(stderr, "\n");
  std::abort();
}

std::string textOf(std::span<const std::byte> body) {
  return {reinterpret_cast<const char*>(body.data()), body.size()};
}

std::vector<std::byte> bytesOf(const std::string& text) {
  const auto* p = reinterpret_cast<const std::byte*>(text.data());
  return {p, p + text.size()};
}

bool finite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

std::uint32_t bits(float v) { return std::bit_cast<std::uint32_t>(v); }

bool sameEntry(const TileEntry& a, const TileEntry& b) {
  return a.key == b.key && a.codec == b.codec && a.offset == b.offset && a.storedBytes == b.storedBytes &&
         a.checksum == b.checksum && bits(a.minHeight) == bits(b.minHeight) && bits(a.maxHeight) == bits(b.maxHeight) &&
         bits(a.error) == bits(b.error) && a.filledVoids == b.filledVoids && a.quadrantError == b.quadrantError;
}

// --- the four readers ---

bool runTile(std::span<const std::byte> body) {
  if (body.size() < kTileHeaderBytes) {
    return false;
  }
  const auto type = SampleType(1 + std::uint8_t(body[0]) % 3);
  const auto codec = Codec(std::uint8_t(body[1]) % 3);
  const int rowLength = 1 + std::uint8_t(body[2]) % kMaxTileSide, rows = 1 + std::uint8_t(body[3]) % kMaxTileSide;
  std::uint32_t checksum = 0;
  for (int k = 0; k < 4; ++k) {
    checksum |= std::uint32_t(std::uint8_t(body[4 + std::size_t(k)])) << (8 * k);
  }
  const auto payload = body.subspan(kTileHeaderBytes);
  const auto raw = terrain::decodeTile(reinterpret_cast<const std::uint8_t*>(payload.data()), payload.size(), rowLength,
                                       rows, type, codec, checksum, "fuzz tile");
  if (!raw) {
    return false;
  }
  if (raw->size() != std::size_t(rowLength) * std::size_t(rows)) {
    broken(StoreTarget::tile, body, "a decoded tile has the wrong number of samples");
  }
  for (const float v : *raw) {
    const bool integral = std::floor(v) == v;
    if ((type == SampleType::Int16 && (!integral || v < -32768 || v > 32767)) ||
        (type == SampleType::UInt16 && (!integral || v < 0 || v > 65535))) {
      broken(StoreTarget::tile, body, "a decoded integer tile holds " + std::to_string(v));
    }
  }
  // The checksum is of the samples, whatever the codec: encoding them again
  // must give it, and decode back to the same bits.
  const auto again = terrain::encodeTile(raw->data(), rowLength, rows, type, codec);
  if (!again || again->checksum != checksum) {
    broken(StoreTarget::tile, body, "a decoded tile does not encode to its checksum");
  }
  const auto back = terrain::decodeTile(again->bytes.data(), again->bytes.size(), rowLength, rows, type, codec,
                                        checksum, "fuzz tile again");
  if (!back || std::memcmp(back->data(), raw->data(), raw->size() * sizeof(float)) != 0) {
    broken(StoreTarget::tile, body, "a decoded tile does not round-trip");
  }
  return true;
}

bool runIndex(std::span<const std::byte> body) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(body.data());
  const std::vector<std::uint8_t> bytes(p, p + body.size());
  const auto entries = terrain::decodeIndex(bytes, "fuzz tiles.idx");
  if (!entries) {
    return false;
  }
  if (bytes.size() < terrain::kIndexHeaderBytes ||
      entries->size() != (bytes.size() - terrain::kIndexHeaderBytes) / terrain::kIndexEntryBytes) {
    broken(StoreTarget::index, body, "the entry count does not match the index's size");
  }
  std::vector<std::uint8_t> encoded;
  terrain::encodeIndex(*entries, encoded);
  const auto again = terrain::decodeIndex(encoded, "fuzz tiles.idx again");
  if (!again || again->size() != entries->size()) {
    broken(StoreTarget::index, body, "a decoded index does not encode and decode again");
  }
  for (std::size_t i = 0; i < entries->size(); ++i) {
    if (!sameEntry((*entries)[i], (*again)[i])) {
      broken(StoreTarget::index, body, "entry " + std::to_string(i) + " changes when encoded again");
    }
  }
  const Manifest& m = fuzzManifest();
  const terrain::TileGrid grid = m.grid();
  bool all = true;
  for (const TileEntry& e : *entries) {
    if (!terrain::checkEntry(e, m, "fuzz tiles.idx").ok()) {
      all = false;
      continue;
    }
    const bool knownCodec = e.codec == Codec::None || e.codec == Codec::Lz4 || e.codec == Codec::Zstd;
    if (!grid.contains(e.key) || !knownCodec || e.offset < terrain::kPackHeaderBytes ||
        e.storedBytes > terrain::maxEncodedBytes(m.tileSize + 1, m.tileSize + 1, m.sampleType, e.codec)) {
      broken(StoreTarget::index, body, "checkEntry accepted entry of tile " + e.key.str() + " that is not valid");
    }
  }
  return all;
}

bool runManifest(std::span<const std::byte> body) {
  const auto m = terrain::manifestFromJson(textOf(body), "fuzz manifest.json");
  if (!m || !terrain::checkManifestGrid(*m, "fuzz manifest.json").ok() ||
      !terrain::checkManifestFrame(*m, "fuzz manifest.json").ok()) {
    return false;
  }
  const std::string json = terrain::manifestToJson(*m);
  const auto again = terrain::manifestFromJson(json, "fuzz manifest.json again");
  if (!again || terrain::manifestToJson(*again) != json) {
    broken(StoreTarget::manifest, body, "an accepted manifest does not write and read back the same");
  }
  // What a reader does with it next: place its samples.
  const terrain::GeoFrame frame(*m);
  for (const auto& [col, row] : {std::array<double, 2>{0, 0}, {double(m->width - 1), double(m->height - 1)}}) {
    const auto at = frame.toMetric(col, row, m->levelStats.front().maxHeight);
    if (!std::isfinite(at[0]) || !std::isfinite(at[1]) || !std::isfinite(at[2])) {
      broken(StoreTarget::manifest, body, "an accepted manifest places a corner sample at a non-finite point");
    }
  }
  // And fly a built-in path over it.
  const auto path = terrain::CameraPath::builtin("flyover", *m);
  if (!path) {
    broken(StoreTarget::manifest, body, "an accepted manifest has no built-in path: " + path.error());
  }
  for (const double t : {0.0, 0.5, 1.0}) {
    const terrain::Camera c = path->at(t, 64, 48);
    if (!finite(c.position) || !finite(c.target)) {
      broken(StoreTarget::manifest, body, "an accepted manifest gives a non-finite camera at t = " + std::to_string(t));
    }
  }
  return true;
}

bool runKeyframes(std::span<const std::byte> body) {
  const Manifest& m = fuzzManifest();
  const terrain::GroundHeight ground = [&](double col, double row) -> terrain::Result<double> {
    if (!(col >= 0 && row >= 0 && col <= m.width - 1 && row <= m.height - 1)) {
      return terrain::fail("outside the store");
    }
    return 100 + 0.5 * col - 0.25 * row;
  };
  const auto path = terrain::CameraPath::fromToml(textOf(body), "fuzz.toml", m, ground);
  if (!path) {
    return false;
  }
  if (path->eyes().empty()) {
    broken(StoreTarget::keyframes, body, "an accepted path has no keyframe");
  }
  for (const double t : {0.0, 0.37, 1.0}) {
    const terrain::Camera c = path->at(t, 64, 48);
    if (!finite(c.position) || !finite(c.target)) {
      broken(StoreTarget::keyframes, body, "an accepted path has a non-finite camera at t = " + std::to_string(t));
    }
  }
  return true;
}

// --- seeds ---

std::vector<std::byte> tileSeed(std::mt19937_64& rng) {
  const auto type = SampleType(1 + rng() % 3);
  const auto codec = Codec(rng() % 3);
  static constexpr int sides[] = {17, 33, 65};
  const int rowLength = rng() % 2 == 0 ? sides[rng() % 3] : 1 + int(rng() % kMaxTileSide);
  const int rows = rng() % 2 == 0 ? rowLength : 1 + int(rng() % kMaxTileSide);
  std::vector<float> raw(std::size_t(rowLength) * std::size_t(rows));
  const bool noisy = rng() % 3 == 0;
  std::uniform_real_distribution<double> unit(0, 1);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < rowLength; ++x) {
      double h = 800 + 300 * std::sin(x * 0.21) * std::cos(y * 0.17) + (noisy ? 400 * unit(rng) : 0);
      h = type == SampleType::Float32 ? h * 1.0137 : std::round(type == SampleType::Int16 ? h - 1000 : h);
      raw[std::size_t(y) * std::size_t(rowLength) + std::size_t(x)] = static_cast<float>(h);
    }
  }
  const auto encoded = terrain::encodeTile(raw.data(), rowLength, rows, type, codec);
  if (!encoded) {
    std::fprintf(stderr, "tile seed: %s\n", encoded.error().c_str());
    std::abort();
  }
  std::vector<std::byte> body{std::byte(static_cast<int>(type) - 1), std::byte(codec), std::byte(rowLength - 1),
                              std::byte(rows - 1)};
  for (int k = 0; k < 4; ++k) {
    body.push_back(std::byte(encoded->checksum >> (8 * k)));
  }
  const auto* p = reinterpret_cast<const std::byte*>(encoded->bytes.data());
  body.insert(body.end(), p, p + encoded->bytes.size());
  return body;
}

std::vector<std::byte> indexSeed(std::mt19937_64& rng) {
  const Manifest& m = fuzzManifest();
  const terrain::TileGrid g = m.grid();
  std::vector<TileEntry> entries;
  std::uint64_t offset = terrain::kPackHeaderBytes;
  for (int l = 0; l < g.levels; ++l) {
    for (int y = 0; y < g.tilesY(l); ++y) {
      for (int x = 0; x < g.tilesX(l); ++x) {
        TileEntry e;
        e.key = {l, x, y};
        e.codec = Codec(rng() % 3);
        const auto largest = terrain::maxEncodedBytes(m.tileSize + 1, m.tileSize + 1, m.sampleType, e.codec);
        e.storedBytes = 1 + std::uint32_t(rng() % largest);
        e.offset = offset;
        offset += e.storedBytes;
        e.checksum = std::uint32_t(rng());
        e.minHeight = float(rng() % 500);
        e.maxHeight = e.minHeight + float(rng() % 900);
        e.error = float(rng() % 50) * 0.5f;
        e.filledVoids = std::uint32_t(rng() % 3 == 0 ? rng() % 17 : 0);
        e.quadrantError = {255, std::uint8_t(rng()), std::uint8_t(rng()), std::uint8_t(rng())};
        entries.push_back(e);
      }
    }
  }
  std::vector<std::uint8_t> bytes;
  terrain::encodeIndex(entries, bytes);
  const auto* p = reinterpret_cast<const std::byte*>(bytes.data());
  return {p, p + bytes.size()};
}

std::vector<std::vector<std::byte>> manifestSeeds() {
  const Manifest& geographic = fuzzManifest();
  Manifest projected = geographic;
  projected.frame = terrain::FrameKind::Projected;
  projected.geoTransform = {500000, 30, 0, 5400000, 0, -30};
  projected.frameOrigin = {501500, 5398950, 0};
  projected.crsWkt = "PROJCS[\"WGS 84 / UTM zone 10N\"]";
  Manifest unreferenced = geographic;
  unreferenced.frame = terrain::FrameKind::Unreferenced;
  unreferenced.geoTransform = {0, 1, 0, 0, 0, 1};
  unreferenced.frameOrigin = {49.5, 34.5, 0};
  unreferenced.spacing = 10;
  unreferenced.crsWkt.clear();
  unreferenced.sampleType = SampleType::Float32;
  unreferenced.codec = Codec::Lz4;
  // The source bounds the geotransform gives, as the tiler writes them.
  for (Manifest* m : {&projected, &unreferenced}) {
    const terrain::GeoFrame frame(*m);
    const auto nw = frame.sourceXY(0, 0);
    const auto se = frame.sourceXY(m->width - 1, m->height - 1);
    m->sourceBounds = {nw[0], se[1], se[0], nw[1]};
  }
  std::vector<std::vector<std::byte>> out;
  for (const Manifest* m : std::initializer_list<const Manifest*>{&geographic, &projected, &unreferenced}) {
    out.push_back(bytesOf(terrain::manifestToJson(*m)));
  }
  return out;
}

std::vector<std::vector<std::byte>> keyframeSeeds() {
  std::vector<std::vector<std::byte>> out;
  for (const auto& name : terrain::CameraPath::builtinNames()) {
    out.push_back(bytesOf(terrain::CameraPath::toToml(*terrain::CameraPath::builtinKeyframes(name), name)));
  }
  out.push_back(bytesOf("name = \"absolute\"\n"
                        "[[keyframe]]\neye = { lon = -123.99, lat = 49.99, alt = 900 }\n"
                        "target = { lon = -123.98, lat = 49.985, agl = 0 }\n"
                        "[[keyframe]]\neye = { col = 10, row = 60, agl = 300.5 }\n"
                        "target = { col = 80.25, row = 5, alt = 120 }\n"
                        "[[keyframe]]\neye = { u = 0.1, v = 0.9, h = 1.5, m = 200 }\n"
                        "target = { u = 0.5, v = 0.5, h = 0, m = 0 }\n"));
  return out;
}

constexpr std::string_view kManifestWords[] = {"null",
                                               "NaN",
                                               "1e999",
                                               "-1e999",
                                               "1e300",
                                               "-1e300",
                                               "-0",
                                               "0",
                                               "-1",
                                               "0.5",
                                               "2147483648",
                                               "-2147483649",
                                               "9223372036854775807",
                                               "18446744073709551616",
                                               "[]",
                                               "{}",
                                               "[",
                                               "]",
                                               "{",
                                               "}",
                                               "\"",
                                               ",",
                                               ":",
                                               "true",
                                               "\"level_stats\"",
                                               "\"width\"",
                                               "\"height\"",
                                               "\"tile_size\"",
                                               "\"levels\"",
                                               "\"frame\"",
                                               "\"geographic\"",
                                               "\"projected\"",
                                               "\"unreferenced\"",
                                               "\"geotransform\"",
                                               "\"frame_origin\"",
                                               "\"float32\"",
                                               "\"uint16\"",
                                               "\"lz4\"",
                                               "\"none\"",
                                               "\"spacing\"",
                                               "\"linear_unit\"",
                                               "\"samples\"",
                                               "\"tiles_xy\"",
                                               "\"step\"",
                                               "\\u0000",
                                               "\\ud800"};
constexpr std::string_view kKeyframeWords[] = {"nan",
                                               "inf",
                                               "-inf",
                                               "+inf",
                                               "1e300",
                                               "-1e300",
                                               "1e9",
                                               "1e10",
                                               "0",
                                               "-0.0",
                                               "-1",
                                               "0.5",
                                               "9223372036854775807",
                                               "0x7f",
                                               "1_000",
                                               "1979-05-27",
                                               "true",
                                               "\"x\"",
                                               "[[keyframe]]\n",
                                               "[keyframe]\n",
                                               "eye = ",
                                               "target = ",
                                               "{ ",
                                               " }",
                                               "u = ",
                                               "v = ",
                                               "h = ",
                                               "m = ",
                                               "lon = ",
                                               "lat = ",
                                               "alt = ",
                                               "agl = ",
                                               "col = ",
                                               "row = ",
                                               ", ",
                                               "\n",
                                               "\"",
                                               "'''",
                                               "[",
                                               "]",
                                               "=",
                                               "name = \"n\"\n",
                                               "description = \"\"\n",
                                               "eye.u = 1\n",
                                               "#"};

} // namespace

std::string_view storeTargetName(StoreTarget t) { return kNames[static_cast<std::size_t>(t) % kNames.size()]; }

std::optional<StoreTarget> storeTargetByName(std::string_view name) {
  for (std::size_t i = 0; i < kNames.size(); ++i) {
    if (kNames[i] == name) {
      return StoreTarget(i);
    }
  }
  return std::nullopt;
}

std::vector<std::byte> storeFuzzInput(StoreTarget target, std::span<const std::byte> body) {
  std::vector<std::byte> input(1 + body.size());
  input[0] = std::byte(target);
  std::copy(body.begin(), body.end(), input.begin() + 1);
  return input;
}

bool runStoreFuzzCase(std::span<const std::byte> input) {
  if (input.empty()) {
    return false;
  }
  const auto body = input.subspan(1);
  switch (StoreTarget(std::uint8_t(input[0]) % storeTargetCount)) {
  case StoreTarget::tile: return runTile(body);
  case StoreTarget::index: return runIndex(body);
  case StoreTarget::manifest: return runManifest(body);
  default: return runKeyframes(body);
  }
}

std::vector<std::vector<std::byte>> storeSeeds(StoreTarget target, std::mt19937_64& rng) {
  std::vector<std::vector<std::byte>> bodies;
  switch (target) {
  case StoreTarget::tile:
    for (int i = 0; i < 32; ++i) {
      bodies.push_back(tileSeed(rng));
    }
    break;
  case StoreTarget::index:
    for (int i = 0; i < 4; ++i) {
      bodies.push_back(indexSeed(rng));
    }
    break;
  case StoreTarget::manifest: bodies = manifestSeeds(); break;
  case StoreTarget::keyframes: bodies = keyframeSeeds(); break;
  }
  std::vector<std::vector<std::byte>> inputs;
  inputs.reserve(bodies.size());
  for (const auto& b : bodies) {
    inputs.push_back(storeFuzzInput(target, b));
  }
  return inputs;
}

const Manifest& fuzzManifest() {
  static const Manifest manifest = [] {
    Manifest m;
    m.generator = "parterra-store-fuzz";
    m.created = "2026-12-16T00:00:00Z";
    m.sources = {{"fuzz.tif", 14000, 100, 70}};
    m.crsWkt = "GEOGCS[\"WGS 84\"]";
    const double arcsecond = 1.0 / 3600;
    m.geoTransform = {-124.0, arcsecond, 0, 50.0, 0, -arcsecond};
    m.frame = terrain::FrameKind::Geographic;
    m.width = 100;
    m.height = 70;
    m.tileSize = 16;
    m.levels = terrain::TileGrid::levelsFor(m.width, m.height, m.tileSize);
    m.frameOrigin = {50.0 - 35 * arcsecond, -124.0 + 50 * arcsecond, 0};
    m.sourceBounds = {-124.0 + 0.5 * arcsecond, 50.0 - 69.5 * arcsecond, -124.0 + 99.5 * arcsecond,
                      50.0 - 0.5 * arcsecond};
    m.metricBounds = {-1000, -1100, 20, 1000, 1100, 480};
    const terrain::TileGrid g = m.grid();
    for (int l = 0; l < g.levels; ++l) {
      terrain::LevelStats s;
      s.level = l;
      s.step = g.step(l);
      s.samplesX = g.samplesX(l);
      s.samplesY = g.samplesY(l);
      s.tilesX = g.tilesX(l);
      s.tilesY = g.tilesY(l);
      s.tiles = std::int64_t{s.tilesX} * s.tilesY;
      s.storedBytes = std::uint64_t(s.tiles) * 300;
      s.minHeight = 20;
      s.maxHeight = 480;
      s.maxError = 4.0f * float(g.levels - l);
      s.spacing = 30.0 * double(s.step);
      m.levelStats.push_back(s);
    }
    // The harness's own check: its store is one every reader accepts.
    const auto back = terrain::manifestFromJson(terrain::manifestToJson(m), "fuzz manifest");
    if (!back || !terrain::checkManifestGrid(*back, "fuzz manifest").ok()) {
      std::fprintf(stderr, "the fuzz manifest is refused: %s\n",
                   back ? terrain::checkManifestGrid(*back, "fuzz manifest").error().c_str() : back.error().c_str());
      std::abort();
    }
    return m;
  }();
  return manifest;
}

std::span<const std::string_view> storeDictionary(StoreTarget target) {
  switch (target) {
  case StoreTarget::manifest: return kManifestWords;
  case StoreTarget::keyframes: return kKeyframeWords;
  default: return {};
  }
}

} // namespace parterra::bench
