// rle-component (thesis fig. 3.9): the r, g, b and a planes, each
// run-length coded on its own; then the depth coder.

#include "Codecs.h"
#include "DepthCoder.h"
#include "Planes.h"
#include "Rle.h"

#include <string>

namespace parallel::codecs {

namespace {

class RleComponentCodec final : public Codec {
public:
  CodecId id() const override { return CodecId::rleComponent; }
  std::string_view name() const override { return "rle-component"; }
  bool lossless() const override { return true; }

  void encode(const PixelRegion& region, std::array<std::uint8_t, 4> /*background*/,
              std::vector<std::byte>& out) const override {
    const std::size_t n = pixelCount(region.rect);
    if (n == 0) {
      return;
    }
    std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
    splitPlanes(region.rgba.data(), n, planes);
    for (std::size_t k = 0; k < 4; ++k) {
      appendByteRuns(planes + k * n, n, out);
    }
    appendDepth(region.depth, rowLength(region.rect), out);
  }

  terrain::Result<void> decode(std::span<const std::byte> payload, PixelRegion& region, bool withDepth) const override {
    const std::size_t n = pixelCount(region.rect);
    if (n == 0) {
      return checkEmptyPayload(name(), payload);
    }
    sizeRegion(region, withDepth);
    std::span<const std::byte> in = payload;
    std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
    for (std::size_t k = 0; k < 4; ++k) {
      if (auto runs = readByteRuns(in, {planes + k * n, n}, "colour plane " + std::to_string(k)); !runs) {
        return codecError(name(), runs.error());
      }
    }
    mergePlanes(planes, n, region.rgba.data());
    if (auto depth = readDepth(in, region.depth, rowLength(region.rect), name()); !depth) {
      return depth;
    }
    return checkFullyRead(name(), in, payload.size());
  }
};

} // namespace

const Codec& rleComponentCodec() {
  static const RleComponentCodec codec;
  return codec;
}

} // namespace parallel::codecs
