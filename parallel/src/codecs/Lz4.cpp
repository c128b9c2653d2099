// lz4: the general compressor payload (GeneralCompressor.h) with LZ4 blocks.

#include "GeneralCompressor.h"

#include <lz4.h>

#include <climits>
#include <string>

namespace parallel::codecs {

namespace {

std::size_t bound(std::size_t n) { return std::size_t(LZ4_compressBound(int(n))); }

std::size_t compress(const std::uint8_t* in, std::size_t n, std::byte* out, std::size_t capacity) {
  return std::size_t(
      LZ4_compress_default(reinterpret_cast<const char*>(in), reinterpret_cast<char*>(out), int(n), int(capacity)));
}

terrain::Result<void> decompress(std::span<const std::byte> block, std::uint8_t* out, std::size_t n,
                                 std::string_view what) {
  if (block.size() > std::size_t(INT_MAX)) {
    return terrain::fail(std::string(what) + ": a block of " + std::to_string(block.size()) + " bytes");
  }
  const int decoded = LZ4_decompress_safe(reinterpret_cast<const char*>(block.data()), reinterpret_cast<char*>(out),
                                          int(block.size()), int(n));
  if (decoded < 0 || std::size_t(decoded) != n) {
    return terrain::fail(std::string(what) + ": the " + std::to_string(block.size()) + "-byte LZ4 block " +
                         (decoded < 0 ? "is damaged" : "decodes to " + std::to_string(decoded) + " bytes") + ", " +
                         std::to_string(n) + " expected");
  }
  return {};
}

} // namespace

const Codec& lz4Codec() {
  static const GeneralCompressorCodec codec(CodecId::lz4, "lz4", {"block", bound, compress, decompress});
  return codec;
}

} // namespace parallel::codecs
