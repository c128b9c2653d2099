#include <terrain/StoreFormat.h>

#include <nlohmann/json.hpp>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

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

namespace {

using nlohmann::json;

// A value of the manifest and its key path ("level_stats[2].spacing").
struct Field {
  const json& value;
  std::string key;
};

// Reads typed fields, naming the key of the first one that is missing or has
// the wrong type. After a failure every read returns a default, so a parser
// reads on and checks ok() once; nothing it calls throws.
class FieldReader {
public:
  explicit FieldReader(std::string where) : where_(std::move(where)) {}
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }

  Field at(const Field& object, const char* key) {
    std::string name = object.key.empty() ? key : object.key + "." + key;
    if (!ok()) {
      return {null(), std::move(name)};
    }
    if (!object.value.is_object()) {
      expected(object, "an object");
      return {null(), std::move(name)};
    }
    const auto it = object.value.find(key);
    if (it == object.value.end()) {
      failWith("key " + name + ": missing");
      return {null(), std::move(name)};
    }
    return {*it, std::move(name)};
  }
  // The elements of an array (of exactly `size` when size >= 0).
  std::vector<Field> elements(const Field& array, long long size = -1) {
    std::vector<Field> out;
    if (!ok()) {
      return out;
    }
    if (!array.value.is_array() || (size >= 0 && std::cmp_not_equal(array.value.size(), size))) {
      expected(array, size >= 0 ? "an array of " + std::to_string(size) + " values" : std::string("an array"));
      return out;
    }
    out.reserve(array.value.size());
    for (std::size_t i = 0; i < array.value.size(); ++i) {
      out.push_back({array.value[i], array.key + "[" + std::to_string(i) + "]"});
    }
    return out;
  }
  std::string text(const Field& f) {
    if (ok() && !f.value.is_string()) {
      expected(f, "a string");
    }
    return ok() ? f.value.get<std::string>() : std::string();
  }
  double number(const Field& f) {
    if (ok() && (!f.value.is_number() || !std::isfinite(f.value.get<double>()))) {
      expected(f, "a finite number");
    }
    return ok() ? f.value.get<double>() : 0.0;
  }
  float number32(const Field& f) {
    const double v = number(f);
    if (ok() && std::abs(v) > double(std::numeric_limits<float>::max())) {
      expected(f, "a finite 32-bit float");
    }
    return ok() ? static_cast<float>(v) : 0.0f;
  }
  template <typename I>
  I integer(const Field& f, I lo = std::numeric_limits<I>::lowest(), I hi = std::numeric_limits<I>::max()) {
    bool inRange = false;
    I v{};
    if (ok() && f.value.is_number_unsigned()) {
      const auto u = f.value.get<std::uint64_t>();
      inRange = std::cmp_greater_equal(u, lo) && std::cmp_less_equal(u, hi);
      v = static_cast<I>(u);
    } else if (ok() && f.value.is_number_integer()) {
      const auto s = f.value.get<std::int64_t>();
      inRange = std::cmp_greater_equal(s, lo) && std::cmp_less_equal(s, hi);
      v = static_cast<I>(s);
    }
    if (ok() && !inRange) {
      expected(f, "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    return ok() ? v : I{};
  }
  template <std::size_t N> std::array<double, N> numbers(const Field& f) {
    std::array<double, N> out{};
    const auto items = elements(f, static_cast<long long>(N));
    for (std::size_t i = 0; i < items.size(); ++i) {
      out[i] = number(items[i]);
    }
    return out;
  }
  // A parse of a name (frame, codec, sample type), its error under the key.
  template <typename E> E named(const Field& f, Result<E> (*parse)(const std::string&)) {
    const std::string name = text(f);
    if (!ok()) {
      return E{};
    }
    auto parsed = parse(name);
    if (!parsed) {
      failWith("key " + f.key + ": " + parsed.error());
      return E{};
    }
    return *parsed;
  }
  void failWith(const std::string& what) {
    if (ok()) {
      error_ = where_ + ": " + what;
    }
  }

private:
  static const json& null() {
    static const json n;
    return n;
  }
  void expected(const Field& f, const std::string& what) {
    std::string got = f.value.type_name();
    if (f.value.is_primitive()) {
      got = f.value.is_null() ? "null" : got + " " + f.value.dump().substr(0, 40);
    }
    failWith("key " + (f.key.empty() ? std::string("(top level)") : f.key) + ": expected " + what + ", got " + got);
  }
  std::string where_;
  std::string error_;
};

} // namespace

Result<Manifest> manifestFromJson(const std::string& text, const std::string& where) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return fail(where + ": not a JSON object (expected a parterra manifest)");
  }
  const Field root{j, ""};
  FieldReader r(where);
  if (const auto format = j.find("format"); format == j.end() || *format != "parterra-tile-store") {
    return fail(where + ": \"format\" is not \"parterra-tile-store\"");
  }
  Manifest m;
  m.version = r.integer<int>(r.at(root, "version"));
  if (r.ok() && !readableVersion(m.version)) {
    return fail(unreadableVersion(where + ": format", m.version));
  }
  m.generator = r.text(r.at(root, "generator"));
  m.created = r.text(r.at(root, "created"));
  for (const Field& s : r.elements(r.at(root, "sources"))) {
    m.sources.push_back({r.text(r.at(s, "path")), r.integer<std::uint64_t>(r.at(s, "bytes")),
                         r.integer<int>(r.at(s, "width"), 0), r.integer<int>(r.at(s, "height"), 0)});
  }
  m.crsWkt = r.text(r.at(root, "crs_wkt"));
  m.geoTransform = r.numbers<6>(r.at(root, "geotransform"));
  m.registration = r.text(r.at(root, "registration"));
  m.frame = r.named(r.at(root, "frame"), parseFrameKind);
  m.frameOrigin = r.numbers<3>(r.at(root, "frame_origin"));
  m.spacing = r.number(r.at(root, "spacing"));
  m.linearUnit = r.number(r.at(root, "linear_unit"));
  m.verticalUnits = r.text(r.at(root, "vertical_units"));
  m.heightScale = r.number(r.at(root, "height_scale"));
  m.heightOffset = r.number(r.at(root, "height_offset"));
  m.sampleType = r.named(r.at(root, "sample_type"), parseSampleType);
  m.codec = r.named(r.at(root, "codec"), parseCodec);
  m.width = r.integer<int>(r.at(root, "width"));
  m.height = r.integer<int>(r.at(root, "height"));
  m.tileSize = r.integer<int>(r.at(root, "tile_size"));
  m.levels = r.integer<int>(r.at(root, "levels"));
  m.filledVoids = r.integer<std::uint64_t>(r.at(root, "filled_voids"));
  m.sourceBounds = r.numbers<4>(r.at(root, "source_bounds"));
  m.metricBounds = r.numbers<6>(r.at(root, "metric_bounds"));
  for (const Field& l : r.elements(r.at(root, "level_stats"))) {
    LevelStats s;
    s.level = r.integer<int>(r.at(l, "level"));
    s.step = r.integer<std::int64_t>(r.at(l, "step"));
    const auto samples = r.elements(r.at(l, "samples"), 2);
    s.samplesX = samples.empty() ? 0 : r.integer<std::int64_t>(samples[0]);
    s.samplesY = samples.empty() ? 0 : r.integer<std::int64_t>(samples[1]);
    const auto tilesXY = r.elements(r.at(l, "tiles_xy"), 2);
    s.tilesX = tilesXY.empty() ? 0 : r.integer<int>(tilesXY[0]);
    s.tilesY = tilesXY.empty() ? 0 : r.integer<int>(tilesXY[1]);
    s.tiles = r.integer<std::int64_t>(r.at(l, "tiles"));
    s.storedBytes = r.integer<std::uint64_t>(r.at(l, "stored_bytes"));
    s.minHeight = r.number32(r.at(l, "min_height"));
    s.maxHeight = r.number32(r.at(l, "max_height"));
    s.maxError = r.number32(r.at(l, "max_error"));
    s.spacing = r.number(r.at(l, "spacing"));
    m.levelStats.push_back(s);
  }
  if (!r.ok()) {
    return fail(r.error());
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
