#include "GeneralCompressor.h"

#include "Planes.h"

#include <string>

namespace parallel::codecs {

void GeneralCompressorCodec::appendBlock(const std::uint8_t* in, std::size_t n, std::vector<std::byte>& out) const {
  const std::size_t start = out.size();
  const std::size_t bound = compressor_.bound(n);
  out.resize(start + bound);
  out.resize(start + compressor_.compress(in, n, out.data() + start, bound));
}

void GeneralCompressorCodec::encode(const PixelRegion& region, std::array<std::uint8_t, 4> /*background*/,
                                    std::vector<std::byte>& out) const {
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

terrain::Result<void> GeneralCompressorCodec::decode(std::span<const std::byte> payload, PixelRegion& region,
                                                     bool withDepth) const {
  const std::size_t n = pixelCount(region.rect);
  if (n == 0) {
    return checkEmptyPayload(name(), payload);
  }
  if (payload.size() < 4) {
    return codecError(name(), std::to_string(payload.size()) + " payload bytes, shorter than the " +
                                  std::string(compressor_.block) + " size");
  }
  std::uint32_t colourBytes = 0;
  std::memcpy(&colourBytes, payload.data(), 4);
  if (colourBytes > payload.size() - 4) {
    return codecError(name(), "a colour " + std::string(compressor_.block) + " of " + std::to_string(colourBytes) +
                                  " bytes in " + std::to_string(payload.size() - 4));
  }
  const auto colour = payload.subspan(4, colourBytes);
  const auto depth = payload.subspan(4 + std::size_t(colourBytes));
  if (!withDepth && !depth.empty()) {
    return checkFullyRead(name(), depth, payload.size());
  }
  sizeRegion(region, withDepth);
  if (auto read = compressor_.decompress(colour, region.rgba.data(), 4 * n, "colour"); !read) {
    return codecError(name(), read.error());
  }
  if (withDepth) {
    std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
    if (auto read = compressor_.decompress(depth, planes, 4 * n, "depth"); !read) {
      return codecError(name(), read.error());
    }
    mergePlanes(planes, n, reinterpret_cast<std::uint8_t*>(region.depth.data()));
  }
  return {};
}

} // namespace parallel::codecs
