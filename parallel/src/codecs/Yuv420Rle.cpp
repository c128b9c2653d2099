// yuv420-rle: yuv420 with its Y, U and V planes run-length coded. The payload: Yuv420Format.h.

#include "Codecs.h"
#include "Yuv420Format.h"

namespace parallel::codecs {

namespace {

class Yuv420RleCodec final : public Codec {
public:
  CodecId id() const override { return CodecId::yuv420Rle; }
  std::string_view name() const override { return "yuv420-rle"; }
  bool lossless() const override { return false; }

  void encode(const PixelRegion& region, std::array<std::uint8_t, 4> background,
              std::vector<std::byte>& out) const override {
    encodeYuv420(region, background, true, out);
  }

  terrain::Result<void> decode(std::span<const std::byte> payload, PixelRegion& region, bool withDepth) const override {
    return decodeYuv420(payload, region, withDepth, true, name());
  }
};

} // namespace

const Codec& yuv420RleCodec() {
  static const Yuv420RleCodec codec;
  return codec;
}

} // namespace parallel::codecs
