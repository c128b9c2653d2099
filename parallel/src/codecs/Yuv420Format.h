#pragma once
// The payload of yuv420 and yuv420-rle (thesis 3.4.2), which differ only in
// whether the Y, U and V planes are run-length coded:
//
//   u8 background r, g, b, a; u8 alpha mode (0: one alpha for every drawn
//   pixel, 1: an alpha plane); u8 that alpha (0 under mode 1);
//   with depth: the depth code (DepthCoder.h), whose zeros are the background;
//   without: the background mask, a bitmap (bit i % 8 of byte i / 8: pixel i
//   is background), run-length coded;
//   mode 1: the alpha plane, run-length coded;
//   Y (one byte per pixel, 0 on background), then U and V (one byte per 2x2
//   block, partial blocks at odd edges included, averaged over the block's
//   drawn pixels only so that no chroma bleeds across silhouettes).
//
// Background pixels decode to exactly the background colour; drawn pixels
// keep their alpha exactly and their colour approximately (BT.601 full range).
// Yuv420Codec is both codecs, told apart by runLengthPlanes.

#include "Codecs.h"

#include <parallel/PixelRegion.h>

#include <terrain/Result.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace parallel::codecs {

class Yuv420Codec final : public NamedCodec {
public:
  constexpr Yuv420Codec(CodecId id, std::string_view name, bool runLengthPlanes)
      : NamedCodec(id, name, false), runLengthPlanes_(runLengthPlanes) {}

  void encode(const PixelRegion& region, std::array<std::uint8_t, 4> background,
              std::vector<std::byte>& out) const override;
  terrain::Result<void> decode(std::span<const std::byte> payload, PixelRegion& region, bool withDepth) const override;

private:
  bool runLengthPlanes_;
};

} // namespace parallel::codecs
