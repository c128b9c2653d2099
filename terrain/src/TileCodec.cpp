#include <terrain/TileCodec.h>

#include <lz4.h>
#include <zstd.h>

#include <cmath>
#include <cstring>

namespace terrain {

namespace {

constexpr int kZstdLevel = 1; // fast; the filter does most of the work

// Per-thread codec state and scratch, reused from tile to tile: allocating a
// zstd context (and touching fresh pages) per tile costs more than the work.
struct Scratch {
  ZSTD_CCtx* cctx = ZSTD_createCCtx();
  ZSTD_DCtx* dctx = ZSTD_createDCtx();
  std::vector<std::uint8_t> le;
  std::vector<std::uint8_t> filtered;
  std::vector<std::uint8_t> compressed;
  Scratch() = default;
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  ~Scratch() {
    ZSTD_freeCCtx(cctx);
    ZSTD_freeDCtx(dctx);
  }
};

Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

void toLittleEndian(const float* raw, std::size_t n, SampleType type, std::uint8_t* out) {
  switch (type) {
  case SampleType::Int16:
    for (std::size_t i = 0; i < n; ++i) {
      const auto v = static_cast<std::uint16_t>(static_cast<std::int16_t>(raw[i]));
      out[2 * i] = static_cast<std::uint8_t>(v);
      out[2 * i + 1] = static_cast<std::uint8_t>(v >> 8);
    }
    break;
  case SampleType::UInt16:
    for (std::size_t i = 0; i < n; ++i) {
      const auto v = static_cast<std::uint16_t>(raw[i]);
      out[2 * i] = static_cast<std::uint8_t>(v);
      out[2 * i + 1] = static_cast<std::uint8_t>(v >> 8);
    }
    break;
  case SampleType::Float32:
    for (std::size_t i = 0; i < n; ++i) {
      std::uint32_t v = 0;
      std::memcpy(&v, &raw[i], 4);
      for (int b = 0; b < 4; ++b) {
        out[4 * i + b] = static_cast<std::uint8_t>(v >> (8 * b));
      }
    }
    break;
  }
}

void fromLittleEndian(const std::uint8_t* in, std::size_t n, SampleType type, float* raw) {
  switch (type) {
  case SampleType::Int16:
    for (std::size_t i = 0; i < n; ++i) {
      const auto v = static_cast<std::uint16_t>(in[2 * i] | (in[2 * i + 1] << 8));
      raw[i] = static_cast<float>(static_cast<std::int16_t>(v));
    }
    break;
  case SampleType::UInt16:
    for (std::size_t i = 0; i < n; ++i) {
      raw[i] = static_cast<float>(in[2 * i] | (in[2 * i + 1] << 8));
    }
    break;
  case SampleType::Float32:
    for (std::size_t i = 0; i < n; ++i) {
      std::uint32_t v = 0;
      for (int b = 0; b < 4; ++b) {
        v |= std::uint32_t{in[4 * i + b]} << (8 * b);
      }
      std::memcpy(&raw[i], &v, 4);
    }
    break;
  }
}

// Little-endian sample bytes -> filtered byte planes.
void filter(const std::uint8_t* le, int rowLength, int rows, SampleType type, std::uint8_t* out) {
  const std::size_t n = std::size_t(rowLength) * rows;
  if (type == SampleType::Float32) {
    for (std::size_t i = 0; i < n; ++i) {
      for (int b = 0; b < 4; ++b) {
        out[b * n + i] = le[4 * i + b];
      }
    }
    return;
  }
  auto at = [le](std::size_t i) { return static_cast<std::uint16_t>(le[2 * i] | (le[2 * i + 1] << 8)); };
  std::uint8_t* lo = out;
  std::uint8_t* hi = out + n;
  for (int r = 0; r < rows; ++r) {
    const std::size_t row = std::size_t(r) * rowLength;
    std::uint16_t prev = r == 0 ? 0 : at(row - rowLength);
    for (int c = 0; c < rowLength; ++c) {
      const std::uint16_t v = at(row + c);
      const auto d = static_cast<std::uint16_t>(v - prev);
      lo[row + c] = static_cast<std::uint8_t>(d);
      hi[row + c] = static_cast<std::uint8_t>(d >> 8);
      prev = v;
    }
  }
}

void unfilter(const std::uint8_t* in, int rowLength, int rows, SampleType type, std::uint8_t* le) {
  const std::size_t n = std::size_t(rowLength) * rows;
  if (type == SampleType::Float32) {
    for (std::size_t i = 0; i < n; ++i) {
      for (int b = 0; b < 4; ++b) {
        le[4 * i + b] = in[b * n + i];
      }
    }
    return;
  }
  const std::uint8_t* lo = in;
  const std::uint8_t* hi = in + n;
  std::uint16_t rowStart = 0;
  for (int r = 0; r < rows; ++r) {
    const std::size_t row = std::size_t(r) * rowLength;
    std::uint16_t prev = rowStart;
    for (int c = 0; c < rowLength; ++c) {
      const auto d = static_cast<std::uint16_t>(lo[row + c] | (hi[row + c] << 8));
      const auto v = static_cast<std::uint16_t>(c == 0 ? rowStart + d : prev + d);
      le[2 * (row + c)] = static_cast<std::uint8_t>(v);
      le[2 * (row + c) + 1] = static_cast<std::uint8_t>(v >> 8);
      prev = v;
      if (c == 0) {
        rowStart = v;
      }
    }
  }
}

} // namespace

Result<EncodedTile> encodeTile(const float* raw, int rowLength, int rows, SampleType type, Codec codec) {
  Scratch& sc = scratch();
  if (sc.cctx == nullptr || sc.dctx == nullptr) {
    return fail("cannot create a zstd context (out of memory)");
  }
  const std::size_t n = std::size_t(rowLength) * rows;
  const std::size_t size = n * sampleBytes(type);
  sc.le.resize(size);
  toLittleEndian(raw, n, type, sc.le.data());
  EncodedTile result;
  result.checksum = crc32(sc.le.data(), size);
  sc.filtered.resize(size);
  filter(sc.le.data(), rowLength, rows, type, sc.filtered.data());
  switch (codec) {
  case Codec::None: result.bytes = sc.filtered; break;
  case Codec::Lz4: {
    sc.compressed.resize(static_cast<std::size_t>(LZ4_compressBound(static_cast<int>(size))));
    const int written = LZ4_compress_default(reinterpret_cast<const char*>(sc.filtered.data()),
                                             reinterpret_cast<char*>(sc.compressed.data()), static_cast<int>(size),
                                             static_cast<int>(sc.compressed.size()));
    if (written <= 0) {
      return fail("lz4 failed to compress a tile");
    }
    result.bytes.assign(sc.compressed.begin(), sc.compressed.begin() + written);
    break;
  }
  case Codec::Zstd: {
    sc.compressed.resize(ZSTD_compressBound(size));
    const std::size_t written =
        ZSTD_compressCCtx(sc.cctx, sc.compressed.data(), sc.compressed.size(), sc.filtered.data(), size, kZstdLevel);
    if (ZSTD_isError(written) != 0) {
      return fail(std::string("zstd failed to compress a tile: ") + ZSTD_getErrorName(written));
    }
    result.bytes.assign(sc.compressed.begin(), sc.compressed.begin() + static_cast<std::ptrdiff_t>(written));
    break;
  }
  }
  return result;
}

std::uint64_t maxEncodedBytes(int rowLength, int rows, SampleType type, Codec codec) {
  const std::uint64_t size = std::uint64_t(rowLength) * std::uint64_t(rows) * sampleBytes(type);
  switch (codec) {
  case Codec::None: return size;
  case Codec::Lz4:
    return size <= LZ4_MAX_INPUT_SIZE ? static_cast<std::uint64_t>(LZ4_compressBound(static_cast<int>(size))) : 0;
  case Codec::Zstd: return ZSTD_compressBound(size);
  }
  return 0;
}

Result<std::vector<float>> decodeTile(const std::uint8_t* data, std::size_t bytes, int rowLength, int rows,
                                      SampleType type, Codec codec, std::uint32_t checksum, const std::string& where) {
  const std::size_t n = std::size_t(rowLength) * rows;
  const std::size_t size = n * sampleBytes(type);
  Scratch& sc = scratch();
  if (sc.dctx == nullptr) {
    return fail(where + ": cannot create a zstd context (out of memory)");
  }
  sc.filtered.resize(size);
  std::uint8_t* filtered = sc.filtered.data();
  switch (codec) {
  case Codec::None:
    if (bytes != size) {
      return fail(where + ": uncompressed payload of " + std::to_string(bytes) + " bytes (expected " +
                  std::to_string(size) + ")");
    }
    std::memcpy(filtered, data, size);
    break;
  case Codec::Lz4: {
    const int got = LZ4_decompress_safe(reinterpret_cast<const char*>(data), reinterpret_cast<char*>(filtered),
                                        static_cast<int>(bytes), static_cast<int>(size));
    if (got != static_cast<int>(size)) {
      return fail(where + ": lz4 payload does not decode to " + std::to_string(size) + " bytes (damaged tile)");
    }
    break;
  }
  case Codec::Zstd: {
    const std::size_t got = ZSTD_decompressDCtx(sc.dctx, filtered, size, data, bytes);
    if (ZSTD_isError(got) || got != size) {
      return fail(where + ": zstd payload does not decode to " + std::to_string(size) + " bytes (" +
                  (ZSTD_isError(got) ? ZSTD_getErrorName(got) : "wrong size") + "; damaged tile)");
    }
    break;
  }
  default: return fail(where + ": unknown codec id " + std::to_string(static_cast<int>(codec)));
  }
  sc.le.resize(size);
  std::uint8_t* le = sc.le.data();
  unfilter(filtered, rowLength, rows, type, le);
  if (crc32(le, size) != checksum) {
    return fail(where + ": checksum mismatch (damaged tile)");
  }
  std::vector<float> raw(n);
  fromLittleEndian(le, n, type, raw.data());
  return raw;
}

} // namespace terrain
