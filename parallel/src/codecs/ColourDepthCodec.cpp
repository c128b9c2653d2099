#include "ColourDepthCodec.h"

#include "DepthCoder.h"
#include "Planes.h"

namespace parallel::codecs {

void ColourDepthCodec::encode(const PixelRegion& region, std::array<std::uint8_t, 4> /*background*/,
                              std::vector<std::byte>& out) const {
  const std::size_t n = pixelCount(region.rect);
  if (n == 0) {
    return;
  }
  colour_.append(region.rgba.data(), n, out);
  appendDepth(region.depth, rowLength(region.rect), out);
}

terrain::Result<void> ColourDepthCodec::decode(std::span<const std::byte> payload, PixelRegion& region,
                                               bool withDepth) const {
  const std::size_t n = pixelCount(region.rect);
  if (n == 0) {
    return checkEmptyPayload(name(), payload);
  }
  sizeRegion(region, withDepth);
  std::span<const std::byte> in = payload;
  if (auto colour = colour_.read(in, region.rgba.data(), n); !colour) {
    return codecError(name(), colour.error());
  }
  if (auto depth = readDepth(in, region.depth, rowLength(region.rect), name()); !depth) {
    return depth;
  }
  return checkFullyRead(name(), in, payload.size());
}

} // namespace parallel::codecs
