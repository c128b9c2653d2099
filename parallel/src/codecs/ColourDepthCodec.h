#pragma once
// The payload of rle64, rle-component and rle-swizzle: the codec's colour
// code, then the depth code (DepthCoder.h) when the region has depth. The
// colour code is self-delimiting, so the parts follow one another unframed.

#include "Codecs.h"

#include <terrain/Result.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace parallel::codecs {

// A colour code over the n rgba pixels (4 * n bytes) of a region, n > 0.
struct ColourCoder {
  void (*append)(const std::uint8_t* rgba, std::size_t n, std::vector<std::byte>& out);
  // Reads the code from the front of `in`, dropping what it read; damaged or
  // short input is an error (without the codec's name), nothing is written
  // past rgba + 4 * n.
  terrain::Result<void> (*read)(std::span<const std::byte>& in, std::uint8_t* rgba, std::size_t n);
};

class ColourDepthCodec final : public NamedCodec {
public:
  constexpr ColourDepthCodec(CodecId id, std::string_view name, ColourCoder colour)
      : NamedCodec(id, name, true), colour_(colour) {}

  void encode(const PixelRegion& region, std::array<std::uint8_t, 4> background,
              std::vector<std::byte>& out) const override;
  terrain::Result<void> decode(std::span<const std::byte> payload, PixelRegion& region, bool withDepth) const override;

private:
  ColourCoder colour_;
};

} // namespace parallel::codecs
