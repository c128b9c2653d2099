// zstd: u32 size of the colour frame, the zstd frame (level 1) of the rgba
// bytes, then (with depth) the frame of the depth floats split into 4 byte
// planes, low bytes first.

#include "Codecs.h"
#include "Planes.h"

#include <zstd.h>

#include <cstdlib>
#include <memory>
#include <string>

namespace parallel::codecs {

namespace {

constexpr int level = 1; // the fast end: compositing is on the frame's critical path

struct ContextDeleter {
  void operator()(ZSTD_CCtx* c) const { ZSTD_freeCCtx(c); }
  void operator()(ZSTD_DCtx* d) const { ZSTD_freeDCtx(d); }
};

// One compression and one decompression context per thread, reused.
ZSTD_CCtx* compressionContext() {
  thread_local const std::unique_ptr<ZSTD_CCtx, ContextDeleter> context(ZSTD_createCCtx());
  return context.get();
}
ZSTD_DCtx* decompressionContext() {
  thread_local const std::unique_ptr<ZSTD_DCtx, ContextDeleter> context(ZSTD_createDCtx());
  return context.get();
}

void appendFrame(const std::uint8_t* in, std::size_t n, std::vector<std::byte>& out) {
  const std::size_t start = out.size();
  const std::size_t bound = ZSTD_compressBound(n);
  out.resize(start + bound);
  const std::size_t written = ZSTD_compressCCtx(compressionContext(), out.data() + start, bound, in, n, level);
  // Compressing into a buffer of the bound cannot fail but for lack of memory.
  if (ZSTD_isError(written) != 0U) {
    std::abort();
  }
  out.resize(start + written);
}

terrain::Result<void> readFrame(std::span<const std::byte> frame, std::uint8_t* out, std::size_t n,
                                std::string_view what) {
  const std::size_t decoded = ZSTD_decompressDCtx(decompressionContext(), out, n, frame.data(), frame.size());
  if (ZSTD_isError(decoded) != 0U) {
    return terrain::fail(std::string(what) + ": the " + std::to_string(frame.size()) +
                         "-byte zstd frame is damaged: " + ZSTD_getErrorName(decoded));
  }
  if (decoded != n) {
    return terrain::fail(std::string(what) + ": the " + std::to_string(frame.size()) + "-byte zstd frame decodes to " +
                         std::to_string(decoded) + " bytes, " + std::to_string(n) + " expected");
  }
  return {};
}

class ZstdCodec final : public Codec {
public:
  CodecId id() const override { return CodecId::zstd; }
  std::string_view name() const override { return "zstd"; }
  bool lossless() const override { return true; }

  void encode(const PixelRegion& region, std::array<std::uint8_t, 4> /*background*/,
              std::vector<std::byte>& out) const override {
    const std::size_t n = pixelCount(region.rect);
    if (n == 0) {
      return;
    }
    const std::size_t sizeAt = out.size();
    appendRaw("\0\0\0\0", 4, out);
    appendFrame(region.rgba.data(), 4 * n, out);
    const auto colourBytes = std::uint32_t(out.size() - sizeAt - 4);
    std::memcpy(out.data() + sizeAt, &colourBytes, 4);
    if (region.hasDepth()) {
      std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
      splitPlanes(reinterpret_cast<const std::uint8_t*>(region.depth.data()), n, planes);
      appendFrame(planes, 4 * n, out);
    }
  }

  terrain::Result<void> decode(std::span<const std::byte> payload, PixelRegion& region, bool withDepth) const override {
    const std::size_t n = pixelCount(region.rect);
    if (n == 0) {
      return checkEmptyPayload(name(), payload);
    }
    std::uint32_t colourBytes = 0;
    if (payload.size() < 4) {
      return codecError(name(), std::to_string(payload.size()) + " payload bytes, shorter than the frame size");
    }
    std::memcpy(&colourBytes, payload.data(), 4);
    if (colourBytes > payload.size() - 4) {
      return codecError(name(), "a colour frame of " + std::to_string(colourBytes) + " bytes in " +
                                    std::to_string(payload.size() - 4));
    }
    const auto colour = payload.subspan(4, colourBytes);
    const auto depth = payload.subspan(4 + std::size_t(colourBytes));
    if (!withDepth && !depth.empty()) {
      return checkFullyRead(name(), depth, payload.size());
    }
    sizeRegion(region, withDepth);
    if (auto read = readFrame(colour, region.rgba.data(), 4 * n, "colour"); !read) {
      return codecError(name(), read.error());
    }
    if (withDepth) {
      std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
      if (auto read = readFrame(depth, planes, 4 * n, "depth"); !read) {
        return codecError(name(), read.error());
      }
      mergePlanes(planes, n, reinterpret_cast<std::uint8_t*>(region.depth.data()));
    }
    return {};
  }
};

} // namespace

const Codec& zstdCodec() {
  static const ZstdCodec codec;
  return codec;
}

} // namespace parallel::codecs
