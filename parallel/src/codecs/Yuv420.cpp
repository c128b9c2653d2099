// yuv420 (lossy, thesis 3.4.2): Y per pixel, U and V per 2x2 block, the planes raw. The payload: Yuv420Format.h.

#include "Codecs.h"
#include "Yuv420Format.h"

namespace parallel::codecs {

namespace {

class Yuv420Codec final : public Codec {
public:
  CodecId id() const override { return CodecId::yuv420; }
  std::string_view name() const override { return "yuv420"; }
  bool lossless() const override { return false; }

  void encode(const PixelRegion& region, std::array<std::uint8_t, 4> background,
              std::vector<std::byte>& out) const override {
    encodeYuv420(region, background, false, out);
  }

  terrain::Result<void> decode(std::span<const std::byte> payload, PixelRegion& region, bool withDepth) const override {
    return decodeYuv420(payload, region, withDepth, false, name());
  }
};

} // namespace

const Codec& yuv420Codec() {
  static const Yuv420Codec codec;
  return codec;
}

} // namespace parallel::codecs
