// rle64 (thesis 3.4.1): the colour as 64-bit tokens, two pixels each,
// run-length coded; an odd last pixel raw; then the depth coder.

#include "Codecs.h"
#include "DepthCoder.h"
#include "Planes.h"
#include "Rle.h"

namespace parallel::codecs {

namespace {

class Rle64Codec final : public Codec {
public:
  CodecId id() const override { return CodecId::rle64; }
  std::string_view name() const override { return "rle64"; }
  bool lossless() const override { return true; }

  void encode(const PixelRegion& region, std::array<std::uint8_t, 4> /*background*/,
              std::vector<std::byte>& out) const override {
    const std::size_t n = pixelCount(region.rect);
    if (n == 0) {
      return;
    }
    appendWordRuns(region.rgba.data(), n / 2, out);
    appendRaw(region.rgba.data() + (n / 2) * 8, (n % 2) * 4, out);
    appendDepth(region.depth, rowLength(region.rect), out);
  }

  terrain::Result<void> decode(std::span<const std::byte> payload, PixelRegion& region, bool withDepth) const override {
    const std::size_t n = pixelCount(region.rect);
    if (n == 0) {
      return checkEmptyPayload(name(), payload);
    }
    sizeRegion(region, withDepth);
    std::span<const std::byte> in = payload;
    if (auto runs = readWordRuns(in, region.rgba.data(), n / 2, "colour"); !runs) {
      return codecError(name(), runs.error());
    }
    if (auto last = readRaw(in, region.rgba.data() + (n / 2) * 8, (n % 2) * 4, "odd last pixel"); !last) {
      return codecError(name(), last.error());
    }
    if (auto depth = readDepth(in, region.depth, rowLength(region.rect), name()); !depth) {
      return depth;
    }
    return checkFullyRead(name(), in, payload.size());
  }
};

} // namespace

const Codec& rle64Codec() {
  static const Rle64Codec codec;
  return codec;
}

} // namespace parallel::codecs
