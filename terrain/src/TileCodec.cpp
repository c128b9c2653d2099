#include <terrain/TileCodec.h>

#include <lz4.h>
#include <zstd.h>

#include <cmath>
#include <cstring>

namespace terrain {

namespace {

constexpr int kZstdLevel = 1; // fast; the filter does most of the work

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
  auto at = [&](std::size_t i) { return static_cast<std::uint16_t>(le[2 * i] | (le[2 * i + 1] << 8)); };
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t prev = i % rowLength != 0 ? i - 1 : (i >= std::size_t(rowLength) ? i - rowLength : n);
    const std::uint16_t d = static_cast<std::uint16_t>(at(i) - (prev == n ? 0 : at(prev)));
    out[i] = static_cast<std::uint8_t>(d);
    out[n + i] = static_cast<std::uint8_t>(d >> 8);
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
  auto at = [&](std::size_t i) { return static_cast<std::uint16_t>(le[2 * i] | (le[2 * i + 1] << 8)); };
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t prev = i % rowLength != 0 ? i - 1 : (i >= std::size_t(rowLength) ? i - rowLength : n);
    const auto d = static_cast<std::uint16_t>(in[i] | (in[n + i] << 8));
    const auto v = static_cast<std::uint16_t>(d + (prev == n ? 0 : at(prev)));
    le[2 * i] = static_cast<std::uint8_t>(v);
    le[2 * i + 1] = static_cast<std::uint8_t>(v >> 8);
  }
}

} // namespace

EncodedTile encodeTile(const float* raw, int rowLength, int rows, SampleType type, Codec codec) {
  const std::size_t n = std::size_t(rowLength) * rows;
  const std::size_t size = n * sampleBytes(type);
  std::vector<std::uint8_t> le(size);
  toLittleEndian(raw, n, type, le.data());
  EncodedTile result;
  result.checksum = crc32(le.data(), size);
  std::vector<std::uint8_t> filtered(size);
  filter(le.data(), rowLength, rows, type, filtered.data());
  switch (codec) {
  case Codec::None: result.bytes = std::move(filtered); break;
  case Codec::Lz4: {
    result.bytes.resize(static_cast<std::size_t>(LZ4_compressBound(static_cast<int>(size))));
    const int written = LZ4_compress_default(reinterpret_cast<const char*>(filtered.data()),
                                             reinterpret_cast<char*>(result.bytes.data()), static_cast<int>(size),
                                             static_cast<int>(result.bytes.size()));
    result.bytes.resize(static_cast<std::size_t>(written));
    break;
  }
  case Codec::Zstd: {
    result.bytes.resize(ZSTD_compressBound(size));
    const std::size_t written =
        ZSTD_compress(result.bytes.data(), result.bytes.size(), filtered.data(), size, kZstdLevel);
    result.bytes.resize(ZSTD_isError(written) ? 0 : written);
    break;
  }
  }
  return result;
}

Result<std::vector<float>> decodeTile(const std::uint8_t* data, std::size_t bytes, int rowLength, int rows,
                                      SampleType type, Codec codec, std::uint32_t checksum, const std::string& where) {
  const std::size_t n = std::size_t(rowLength) * rows;
  const std::size_t size = n * sampleBytes(type);
  std::vector<std::uint8_t> filtered(size);
  switch (codec) {
  case Codec::None:
    if (bytes != size) {
      return fail(where + ": uncompressed payload of " + std::to_string(bytes) + " bytes (expected " +
                  std::to_string(size) + ")");
    }
    std::memcpy(filtered.data(), data, size);
    break;
  case Codec::Lz4: {
    const int got = LZ4_decompress_safe(reinterpret_cast<const char*>(data), reinterpret_cast<char*>(filtered.data()),
                                        static_cast<int>(bytes), static_cast<int>(size));
    if (got != static_cast<int>(size)) {
      return fail(where + ": lz4 payload does not decode to " + std::to_string(size) + " bytes (damaged tile)");
    }
    break;
  }
  case Codec::Zstd: {
    const std::size_t got = ZSTD_decompress(filtered.data(), size, data, bytes);
    if (ZSTD_isError(got) || got != size) {
      return fail(where + ": zstd payload does not decode to " + std::to_string(size) + " bytes (" +
                  (ZSTD_isError(got) ? ZSTD_getErrorName(got) : "wrong size") + "; damaged tile)");
    }
    break;
  }
  default: return fail(where + ": unknown codec id " + std::to_string(static_cast<int>(codec)));
  }
  std::vector<std::uint8_t> le(size);
  unfilter(filtered.data(), rowLength, rows, type, le.data());
  if (crc32(le.data(), size) != checksum) {
    return fail(where + ": checksum mismatch (damaged tile)");
  }
  std::vector<float> raw(n);
  fromLittleEndian(le.data(), n, type, raw.data());
  return raw;
}

} // namespace terrain
