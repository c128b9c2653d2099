#include <terrain/StoreFormat.h>

#include <nlohmann/json.hpp>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace terrain {

namespace {

template <typename E>
Result<E> parseName(const std::string& s, std::initializer_list<std::pair<const char*, E>> names, const char* what) {
  std::string valid;
  for (const auto& [name, value] : names) {
    if (s == name) {
      return value;
    }
    valid += valid.empty() ? name : std::string(", ") + name;
  }
  return fail("unknown " + std::string(what) + " '" + s + "' (expected one of: " + valid + ")");
}

void putU16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void putU32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) {
    p[i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
}
void putU64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) {
    p[i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
}
void putF32(std::uint8_t* p, float f) {
  std::uint32_t v = 0;
  std::memcpy(&v, &f, 4);
  putU32(p, v);
}
std::uint32_t getU32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) {
    v |= std::uint32_t{p[i]} << (8 * i);
  }
  return v;
}
std::uint64_t getU64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) {
    v |= std::uint64_t{p[i]} << (8 * i);
  }
  return v;
}
float getF32(const std::uint8_t* p) {
  const std::uint32_t v = getU32(p);
  float f = 0;
  std::memcpy(&f, &v, 4);
  return f;
}

} // namespace

std::string toString(SampleType t) {
  switch (t) {
  case SampleType::Int16: return "int16";
  case SampleType::UInt16: return "uint16";
  case SampleType::Float32: return "float32";
  }
  return "?";
}

std::string toString(Codec c) {
  switch (c) {
  case Codec::None: return "none";
  case Codec::Lz4: return "lz4";
  case Codec::Zstd: return "zstd";
  }
  return "?";
}

std::string toString(FrameKind k) {
  switch (k) {
  case FrameKind::Geographic: return "geographic-enu";
  case FrameKind::Projected: return "projected";
  case FrameKind::Unreferenced: return "unreferenced";
  }
  return "?";
}

Result<SampleType> parseSampleType(const std::string& s) {
  return parseName<SampleType>(
      s, {{"int16", SampleType::Int16}, {"uint16", SampleType::UInt16}, {"float32", SampleType::Float32}},
      "sample type");
}

Result<Codec> parseCodec(const std::string& s) {
  return parseName<Codec>(s, {{"none", Codec::None}, {"lz4", Codec::Lz4}, {"zstd", Codec::Zstd}}, "codec");
}

Result<FrameKind> parseFrameKind(const std::string& s) {
  return parseName<FrameKind>(s,
                              {{"geographic-enu", FrameKind::Geographic},
                               {"projected", FrameKind::Projected},
                               {"unreferenced", FrameKind::Unreferenced}},
                              "frame");
}

std::size_t sampleBytes(SampleType t) { return t == SampleType::Float32 ? 4 : 2; }

std::uint32_t crc32(const void* data, std::size_t bytes, std::uint32_t crc) {
  const auto* p = static_cast<const Bytef*>(data);
  uLong c = crc;
  while (bytes > 0) {
    const auto chunk = static_cast<uInt>(std::min<std::size_t>(bytes, 1u << 30));
    c = ::crc32(c, p, chunk);
    p += chunk;
    bytes -= chunk;
  }
  return static_cast<std::uint32_t>(c);
}

std::string manifestToJson(const Manifest& m) {
  using nlohmann::json;
  json j;
  j["format"] = "parterra-tile-store";
  j["version"] = m.version;
  j["generator"] = m.generator;
  j["created"] = m.created;
  json sources = json::array();
  for (const auto& s : m.sources) {
    sources.push_back({{"path", s.path}, {"bytes", s.bytes}, {"width", s.width}, {"height", s.height}});
  }
  j["sources"] = sources;
  j["crs_wkt"] = m.crsWkt;
  j["geotransform"] = m.geoTransform;
  j["registration"] = m.registration;
  j["frame"] = toString(m.frame);
  j["frame_origin"] = m.frameOrigin;
  j["spacing"] = m.spacing;
  j["linear_unit"] = m.linearUnit;
  j["vertical_units"] = m.verticalUnits;
  j["height_scale"] = m.heightScale;
  j["height_offset"] = m.heightOffset;
  j["sample_type"] = toString(m.sampleType);
  j["codec"] = toString(m.codec);
  j["width"] = m.width;
  j["height"] = m.height;
  j["tile_size"] = m.tileSize;
  j["levels"] = m.levels;
  j["filled_voids"] = m.filledVoids;
  j["source_bounds"] = m.sourceBounds;
  j["metric_bounds"] = m.metricBounds;
  json levels = json::array();
  for (const auto& l : m.levelStats) {
    levels.push_back({{"level", l.level},
                      {"step", l.step},
                      {"samples", {l.samplesX, l.samplesY}},
                      {"tiles_xy", {l.tilesX, l.tilesY}},
                      {"tiles", l.tiles},
                      {"stored_bytes", l.storedBytes},
                      {"min_height", l.minHeight},
                      {"max_height", l.maxHeight},
                      {"max_error", l.maxError},
                      {"spacing", l.spacing}});
  }
  j["level_stats"] = levels;
  return j.dump(2) + "\n";
}

Result<Manifest> manifestFromJson(const std::string& text, const std::string& where) {
  using nlohmann::json;
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return fail(where + ": not a JSON object (expected a parterra manifest)");
  }
  if (j.value("format", std::string()) != "parterra-tile-store") {
    return fail(where + ": \"format\" is not \"parterra-tile-store\"");
  }
  Manifest m;
  try {
    m.version = j.at("version").get<int>();
    if (!readableVersion(m.version)) {
      return fail(unreadableVersion(where + ": format", m.version));
    }
    m.generator = j.at("generator").get<std::string>();
    m.created = j.at("created").get<std::string>();
    for (const auto& s : j.at("sources")) {
      m.sources.push_back({s.at("path").get<std::string>(), s.at("bytes").get<std::uint64_t>(),
                           s.at("width").get<int>(), s.at("height").get<int>()});
    }
    m.crsWkt = j.at("crs_wkt").get<std::string>();
    m.geoTransform = j.at("geotransform").get<std::array<double, 6>>();
    m.registration = j.at("registration").get<std::string>();
    auto frame = parseFrameKind(j.at("frame").get<std::string>());
    if (!frame) {
      return fail(where + ": " + frame.error());
    }
    m.frame = *frame;
    m.frameOrigin = j.at("frame_origin").get<std::array<double, 3>>();
    m.spacing = j.at("spacing").get<double>();
    m.linearUnit = j.at("linear_unit").get<double>();
    m.verticalUnits = j.at("vertical_units").get<std::string>();
    m.heightScale = j.at("height_scale").get<double>();
    m.heightOffset = j.at("height_offset").get<double>();
    auto type = parseSampleType(j.at("sample_type").get<std::string>());
    if (!type) {
      return fail(where + ": " + type.error());
    }
    m.sampleType = *type;
    auto codec = parseCodec(j.at("codec").get<std::string>());
    if (!codec) {
      return fail(where + ": " + codec.error());
    }
    m.codec = *codec;
    m.width = j.at("width").get<int>();
    m.height = j.at("height").get<int>();
    m.tileSize = j.at("tile_size").get<int>();
    m.levels = j.at("levels").get<int>();
    m.filledVoids = j.at("filled_voids").get<std::uint64_t>();
    m.sourceBounds = j.at("source_bounds").get<std::array<double, 4>>();
    m.metricBounds = j.at("metric_bounds").get<std::array<double, 6>>();
    for (const auto& l : j.at("level_stats")) {
      LevelStats s;
      s.level = l.at("level").get<int>();
      s.step = l.at("step").get<std::int64_t>();
      s.samplesX = l.at("samples").at(0).get<std::int64_t>();
      s.samplesY = l.at("samples").at(1).get<std::int64_t>();
      s.tilesX = l.at("tiles_xy").at(0).get<int>();
      s.tilesY = l.at("tiles_xy").at(1).get<int>();
      s.tiles = l.at("tiles").get<std::int64_t>();
      s.storedBytes = l.at("stored_bytes").get<std::uint64_t>();
      s.minHeight = l.at("min_height").get<float>();
      s.maxHeight = l.at("max_height").get<float>();
      s.maxError = l.at("max_error").get<float>();
      s.spacing = l.at("spacing").get<double>();
      m.levelStats.push_back(s);
    }
  } catch (const json::exception& e) {
    return fail(where + ": malformed manifest: " + e.what());
  }
  const bool pow2 = m.tileSize >= 2 && (m.tileSize & (m.tileSize - 1)) == 0;
  if (!pow2 || m.tileSize > 4096) {
    return fail(where + ": tile_size " + std::to_string(m.tileSize) + " is not a power of two in [2, 4096]");
  }
  if (m.width > (1 << 28) || m.height > (1 << 28)) {
    return fail(where + ": raster of " + std::to_string(m.width) + "x" + std::to_string(m.height) +
                " samples is beyond what a store can hold (2^28 per side)");
  }
  if (m.width < 2 || m.height < 2) {
    return fail(where + ": raster of " + std::to_string(m.width) + "x" + std::to_string(m.height) +
                " samples (expected at least 2x2)");
  }
  if (m.levels != TileGrid::levelsFor(m.width, m.height, m.tileSize)) {
    return fail(where + ": levels = " + std::to_string(m.levels) + " does not match a " + std::to_string(m.width) +
                "x" + std::to_string(m.height) + " raster in tiles of " + std::to_string(m.tileSize) + " (expected " +
                std::to_string(TileGrid::levelsFor(m.width, m.height, m.tileSize)) + ")");
  }
  return m;
}

std::vector<std::uint8_t> packHeader() {
  std::vector<std::uint8_t> h(kPackHeaderBytes, 0);
  std::memcpy(h.data(), kPackMagic.data(), 8);
  putU32(h.data() + 8, kFormatVersion);
  return h;
}

std::string unreadableVersion(const std::string& what, long long version) {
  return what + " version " + std::to_string(version) + ", this build reads versions " +
         std::to_string(kOldestReadableVersion) + " to " + std::to_string(kFormatVersion);
}

std::uint8_t quadrantErrorCode(double quadrantError, float error) {
  if (!(error > 0.0f) || quadrantError <= 0.0) {
    return 0;
  }
  int k = std::clamp(static_cast<int>(std::ceil(255.0 * quadrantError / double(error))), 0, 255);
  // The decoded bound is computed as double(error) * k / 255: make sure that it holds.
  while (k < 255 && double(error) * k / 255.0 < quadrantError) {
    ++k;
  }
  return static_cast<std::uint8_t>(k);
}

void encodeIndex(const std::vector<TileEntry>& entries, std::vector<std::uint8_t>& out) {
  out.assign(kIndexHeaderBytes + entries.size() * kIndexEntryBytes, 0);
  std::uint8_t* p = out.data() + kIndexHeaderBytes;
  for (const auto& e : entries) {
    p[0] = static_cast<std::uint8_t>(e.key.level);
    p[1] = static_cast<std::uint8_t>(e.codec);
    putU16(p + 2, 0);
    putU32(p + 4, static_cast<std::uint32_t>(e.key.x));
    putU32(p + 8, static_cast<std::uint32_t>(e.key.y));
    putU64(p + 12, e.offset);
    putU32(p + 20, e.storedBytes);
    putU32(p + 24, e.checksum);
    putF32(p + 28, e.minHeight);
    putF32(p + 32, e.maxHeight);
    putF32(p + 36, e.error);
    putU32(p + 40, e.filledVoids);
    std::copy(e.quadrantError.begin(), e.quadrantError.end(), p + 44);
    p += kIndexEntryBytes;
  }
  std::memcpy(out.data(), kIndexMagic.data(), 8);
  putU32(out.data() + 8, kFormatVersion);
  putU32(out.data() + 12, static_cast<std::uint32_t>(entries.size()));
  putU32(out.data() + 16, static_cast<std::uint32_t>(kIndexEntryBytes));
  putU32(out.data() + 20, crc32(out.data() + kIndexHeaderBytes, out.size() - kIndexHeaderBytes));
}

Result<std::vector<TileEntry>> decodeIndex(const std::vector<std::uint8_t>& bytes, const std::string& where) {
  if (bytes.size() < kIndexHeaderBytes || std::memcmp(bytes.data(), kIndexMagic.data(), 8) != 0) {
    return fail(where + ": not a parterra tile index (bad magic or shorter than its header)");
  }
  const std::uint32_t version = getU32(bytes.data() + 8);
  if (!readableVersion(version)) {
    return fail(unreadableVersion(where + ": index", version));
  }
  const std::uint32_t count = getU32(bytes.data() + 12);
  const std::uint32_t entryBytes = getU32(bytes.data() + 16);
  if (entryBytes != kIndexEntryBytes) {
    return fail(where + ": index entries of " + std::to_string(entryBytes) + " bytes (expected " +
                std::to_string(kIndexEntryBytes) + ")");
  }
  const std::uint64_t expected = kIndexHeaderBytes + std::uint64_t{count} * kIndexEntryBytes;
  if (bytes.size() != expected) {
    return fail(where + ": index is " + std::to_string(bytes.size()) + " bytes, its header promises " +
                std::to_string(count) + " entries = " + std::to_string(expected) + " bytes (truncated?)");
  }
  if (crc32(bytes.data() + kIndexHeaderBytes, bytes.size() - kIndexHeaderBytes) != getU32(bytes.data() + 20)) {
    return fail(where + ": index checksum mismatch (the index is damaged)");
  }
  std::vector<TileEntry> entries(count);
  const std::uint8_t* p = bytes.data() + kIndexHeaderBytes;
  for (auto& e : entries) {
    e.key.level = p[0];
    e.codec = static_cast<Codec>(p[1]);
    e.key.x = static_cast<int>(getU32(p + 4));
    e.key.y = static_cast<int>(getU32(p + 8));
    e.offset = getU64(p + 12);
    e.storedBytes = getU32(p + 20);
    e.checksum = getU32(p + 24);
    e.minHeight = getF32(p + 28);
    e.maxHeight = getF32(p + 32);
    e.error = getF32(p + 36);
    e.filledVoids = getU32(p + 40);
    if (version >= 2) {
      std::copy_n(p + 44, 4, e.quadrantError.begin());
      // A tile's error is its largest quadrant's: that one codes to 255.
      const std::uint8_t largest = *std::max_element(e.quadrantError.begin(), e.quadrantError.end());
      if (e.error > 0.0f && largest != 255) {
        return fail(where + ": entry " + std::to_string(&e - entries.data()) + " (tile " + e.key.str() +
                    "): quadrant error codes up to " + std::to_string(largest) +
                    " (expected the largest at 255; the index is damaged)");
      }
    }
    p += kIndexEntryBytes;
  }
  return entries;
}

} // namespace terrain
