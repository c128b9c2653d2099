#pragma once
// The wire values of the image codecs (Codec.h), apart from the codecs
// themselves so that PixelRegion.h can name one without including Codec.h.

#include <cstdint>

namespace parallel {

// The wire value of each codec (PixelRegion's region header); never reuse one.
enum class CodecId : std::uint8_t {
  none = 0,
  rle64 = 1,
  rleComponent = 2,
  rleSwizzle = 3,
  yuv420 = 4,
  yuv420Rle = 5,
  lz4 = 6,
  zstd = 7,
};
inline constexpr int codecCount = 8;

} // namespace parallel
