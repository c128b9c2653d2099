#pragma once
// The payload of lz4 and zstd, which differ only in the general compressor
// of the blocks: u32 size of the colour block, the block of the rgba bytes,
// then (with depth) the block of the depth floats split into 4 byte planes,
// low bytes first (the exponent and high mantissa planes match well).

#include "Codecs.h"

#include <terrain/Result.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace parallel::codecs {

// One library's block compressor.
struct BlockCompressor {
  std::string_view block; // what the library calls its unit in error messages: "block", "frame"
  // The most bytes compress writes for n bytes in.
  std::size_t (*bound)(std::size_t n);
  // Compresses n bytes into out (room for bound(n)) and returns the bytes written.
  std::size_t (*compress)(const std::uint8_t* in, std::size_t n, std::byte* out, std::size_t capacity);
  // Decompresses the whole block into exactly n bytes at out; anything else
  // is an error naming `what` (without the codec's name).
  terrain::Result<void> (*decompress)(std::span<const std::byte> block, std::uint8_t* out, std::size_t n,
                                      std::string_view what);
};

class GeneralCompressorCodec final : public NamedCodec {
public:
  constexpr GeneralCompressorCodec(CodecId id, std::string_view name, BlockCompressor compressor)
      : NamedCodec(id, name, true), compressor_(compressor) {}

  void encode(const PixelRegion& region, std::array<std::uint8_t, 4> background,
              std::vector<std::byte>& out) const override;
  terrain::Result<void> decode(std::span<const std::byte> payload, PixelRegion& region, bool withDepth) const override;

private:
  void appendBlock(const std::uint8_t* in, std::size_t n, std::vector<std::byte>& out) const;

  BlockCompressor compressor_;
};

} // namespace parallel::codecs
