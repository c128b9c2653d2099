// lz4: u32 size of the colour block, the LZ4 block of the rgba bytes, then
// (with depth) the LZ4 block of the depth floats split into 4 byte planes
// (low bytes first: the exponent and high mantissa planes match well).

#include "Codecs.h"
#include "Planes.h"

#include <lz4.h>

#include <climits>
#include <string>

namespace parallel::codecs {

namespace {

void appendBlock(const std::uint8_t* in, std::size_t n, std::vector<std::byte>& out) {
  const std::size_t start = out.size();
  out.resize(start + std::size_t(LZ4_compressBound(int(n))));
  const int written =
      LZ4_compress_default(reinterpret_cast<const char*>(in), reinterpret_cast<char*>(out.data() + start), int(n),
                           LZ4_compressBound(int(n)));
  out.resize(start + std::size_t(written));
}

terrain::Result<void> readBlock(std::span<const std::byte> block, std::uint8_t* out, std::size_t n,
                                std::string_view what) {
  if (block.size() > std::size_t(INT_MAX)) {
    return terrain::fail(std::string(what) + ": a block of " + std::to_string(block.size()) + " bytes");
  }
  const int decoded = LZ4_decompress_safe(reinterpret_cast<const char*>(block.data()), reinterpret_cast<char*>(out),
                                          int(block.size()), int(n));
  if (decoded < 0 || std::size_t(decoded) != n) {
    return terrain::fail(std::string(what) + ": the " + std::to_string(block.size()) + "-byte LZ4 block " +
                         (decoded < 0 ? "is damaged" : "decodes to " + std::to_string(decoded) + " bytes") + ", " +
                         std::to_string(n) + " expected");
  }
  return {};
}

class Lz4Codec final : public Codec {
public:
  CodecId id() const override { return CodecId::lz4; }
  std::string_view name() const override { return "lz4"; }
  bool lossless() const override { return true; }

  void encode(const PixelRegion& region, std::array<std::uint8_t, 4> /*background*/,
              std::vector<std::byte>& out) const override {
    const std::size_t n = pixelCount(region.rect);
    if (n == 0) {
      return;
    }
    const std::size_t sizeAt = out.size();
    appendRaw("\0\0\0\0", 4, out);
    appendBlock(region.rgba.data(), 4 * n, out);
    const auto colourBytes = std::uint32_t(out.size() - sizeAt - 4);
    std::memcpy(out.data() + sizeAt, &colourBytes, 4);
    if (region.hasDepth()) {
      std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
      splitPlanes(reinterpret_cast<const std::uint8_t*>(region.depth.data()), n, planes);
      appendBlock(planes, 4 * n, out);
    }
  }

  terrain::Result<void> decode(std::span<const std::byte> payload, PixelRegion& region, bool withDepth) const override {
    const std::size_t n = pixelCount(region.rect);
    if (n == 0) {
      return checkEmptyPayload(name(), payload);
    }
    std::uint32_t colourBytes = 0;
    if (payload.size() < 4) {
      return codecError(name(), std::to_string(payload.size()) + " payload bytes, shorter than the block size");
    }
    std::memcpy(&colourBytes, payload.data(), 4);
    if (colourBytes > payload.size() - 4) {
      return codecError(name(), "a colour block of " + std::to_string(colourBytes) + " bytes in " +
                                    std::to_string(payload.size() - 4));
    }
    const auto colour = payload.subspan(4, colourBytes);
    const auto depth = payload.subspan(4 + std::size_t(colourBytes));
    if (!withDepth && !depth.empty()) {
      return checkFullyRead(name(), depth, payload.size());
    }
    sizeRegion(region, withDepth);
    if (auto read = readBlock(colour, region.rgba.data(), 4 * n, "colour"); !read) {
      return codecError(name(), read.error());
    }
    if (withDepth) {
      std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
      if (auto read = readBlock(depth, planes, 4 * n, "depth"); !read) {
        return codecError(name(), read.error());
      }
      mergePlanes(planes, n, reinterpret_cast<std::uint8_t*>(region.depth.data()));
    }
    return {};
  }
};

} // namespace

const Codec& lz4Codec() {
  static const Lz4Codec codec;
  return codec;
}

} // namespace parallel::codecs
