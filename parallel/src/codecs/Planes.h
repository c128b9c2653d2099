#pragma once
// Helpers the codecs share: pixel counts, byte planes of 4-byte values, the
// per-thread scratch buffers the planes live in, and payload framing.

#include <parallel/PixelRegion.h>

#include <terrain/Result.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace parallel::codecs {

inline std::size_t pixelCount(const terrain::ScreenRect& r) {
  return r.empty() ? 0 : std::size_t(r.x1 - r.x0) * std::size_t(r.y1 - r.y0);
}

inline std::size_t rowLength(const terrain::ScreenRect& r) { return r.empty() ? 0 : std::size_t(r.x1 - r.x0); }

// A buffer of at least `bytes` bytes owned by the calling thread, one per
// slot; it grows and is never shrunk (up to a frame's planes per slot), so
// that encoding and decoding allocate nothing per frame. The contents are
// whatever the last user of the slot left.
enum class Scratch { planes, planes2 };
inline std::uint8_t* scratch(Scratch slot, std::size_t bytes) {
  thread_local std::vector<std::uint8_t> buffers[2];
  auto& buffer = buffers[static_cast<int>(slot)];
  if (buffer.size() < bytes) {
    buffer.resize(bytes);
  }
  return buffer.data();
}

// Splits n 4-byte values into 4 planes of n bytes (plane k: byte k of each).
inline void splitPlanes(const std::uint8_t* in, std::size_t n, std::uint8_t* planes) {
  std::uint8_t* p0 = planes;
  std::uint8_t* p1 = planes + n;
  std::uint8_t* p2 = planes + 2 * n;
  std::uint8_t* p3 = planes + 3 * n;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t v;
    std::memcpy(&v, in + 4 * i, 4);
    p0[i] = std::uint8_t(v);
    p1[i] = std::uint8_t(v >> 8);
    p2[i] = std::uint8_t(v >> 16);
    p3[i] = std::uint8_t(v >> 24);
  }
}

// The inverse of splitPlanes.
inline void mergePlanes(const std::uint8_t* planes, std::size_t n, std::uint8_t* out) {
  const std::uint8_t* p0 = planes;
  const std::uint8_t* p1 = planes + n;
  const std::uint8_t* p2 = planes + 2 * n;
  const std::uint8_t* p3 = planes + 3 * n;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t v =
        std::uint32_t(p0[i]) | std::uint32_t(p1[i]) << 8 | std::uint32_t(p2[i]) << 16 | std::uint32_t(p3[i]) << 24;
    std::memcpy(out + 4 * i, &v, 4);
  }
}

// Sizes region.rgba (and region.depth when withDepth) for region.rect.
inline void sizeRegion(PixelRegion& region, bool withDepth) {
  const std::size_t n = pixelCount(region.rect);
  region.rgba.resize(n * 4);
  region.depth.resize(withDepth ? n : 0);
}

inline terrain::Error codecError(std::string_view codec, const std::string& what) {
  return terrain::fail(std::string(codec) + ": " + what);
}

// An empty region's payload is empty under every codec.
inline terrain::Result<void> checkEmptyPayload(std::string_view codec, std::span<const std::byte> payload) {
  if (!payload.empty()) {
    return codecError(codec, std::to_string(payload.size()) + " payload bytes for an empty region");
  }
  return {};
}

// Everything of the payload must have been read.
inline terrain::Result<void> checkFullyRead(std::string_view codec, std::span<const std::byte> rest,
                                            std::size_t payloadBytes) {
  if (!rest.empty()) {
    return codecError(codec, std::to_string(rest.size()) + " bytes left over after the pixels, of " +
                                 std::to_string(payloadBytes));
  }
  return {};
}

// Takes `bytes` raw bytes from the front of `in` into out.
inline terrain::Result<void> readRaw(std::span<const std::byte>& in, std::uint8_t* out, std::size_t bytes,
                                     std::string_view what) {
  if (in.size() < bytes) {
    return terrain::fail(std::string(what) + ": " + std::to_string(bytes) + " bytes expected, " +
                         std::to_string(in.size()) + " left");
  }
  if (bytes > 0) {
    std::memcpy(out, in.data(), bytes);
  }
  in = in.subspan(bytes);
  return {};
}

inline void appendRaw(const void* data, std::size_t bytes, std::vector<std::byte>& out) {
  const auto* p = static_cast<const std::byte*>(data);
  out.insert(out.end(), p, p + bytes);
}

} // namespace parallel::codecs
