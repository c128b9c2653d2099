// none: rgba rows top first, then the depth floats, as they are in memory.

#include "Codecs.h"
#include "Planes.h"

#include <string>

namespace parallel::codecs {

namespace {

class RawCodec final : public NamedCodec {
public:
  constexpr RawCodec() : NamedCodec(CodecId::none, "none", true) {}

  void encode(const PixelRegion& region, std::array<std::uint8_t, 4> /*background*/,
              std::vector<std::byte>& out) const override {
    appendRaw(region.rgba.data(), region.rgba.size(), out);
    appendRaw(region.depth.data(), region.depth.size() * sizeof(float), out);
  }

  terrain::Result<void> decode(std::span<const std::byte> payload, PixelRegion& region, bool withDepth) const override {
    const std::size_t n = pixelCount(region.rect);
    const std::size_t expected = n * (withDepth ? 8 : 4);
    if (payload.size() != expected) {
      return codecError(name(), std::to_string(payload.size()) + " payload bytes for " + std::to_string(n) +
                                    " pixels, " + std::to_string(expected) + " expected");
    }
    sizeRegion(region, withDepth);
    if (n > 0) {
      std::memcpy(region.rgba.data(), payload.data(), n * 4);
    }
    if (withDepth && n > 0) {
      std::memcpy(region.depth.data(), payload.data() + n * 4, n * sizeof(float));
    }
    return {};
  }
};

} // namespace

const Codec& rawCodec() {
  static const RawCodec codec;
  return codec;
}

} // namespace parallel::codecs
