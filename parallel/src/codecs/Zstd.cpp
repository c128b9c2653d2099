// zstd: the general compressor payload (GeneralCompressor.h) with zstd
// frames (level 1).

#include "GeneralCompressor.h"

#include <zstd.h>

#include <cstdlib>
#include <memory>
#include <string>

namespace parallel::codecs {

namespace {

constexpr int level = 1; // the fast end: compositing is on the frame's critical path

struct ContextDeleter {
  void operator()(ZSTD_CCtx* c) const { ZSTD_freeCCtx(c); }
  void operator()(ZSTD_DCtx* d) const { ZSTD_freeDCtx(d); }
};

// One compression and one decompression context per thread, reused.
ZSTD_CCtx* compressionContext() {
  thread_local const std::unique_ptr<ZSTD_CCtx, ContextDeleter> context(ZSTD_createCCtx());
  return context.get();
}
ZSTD_DCtx* decompressionContext() {
  thread_local const std::unique_ptr<ZSTD_DCtx, ContextDeleter> context(ZSTD_createDCtx());
  return context.get();
}

std::size_t bound(std::size_t n) { return ZSTD_compressBound(n); }

std::size_t compress(const std::uint8_t* in, std::size_t n, std::byte* out, std::size_t capacity) {
  const std::size_t written = ZSTD_compressCCtx(compressionContext(), out, capacity, in, n, level);
  // Compressing into a buffer of the bound cannot fail but for lack of memory.
  if (ZSTD_isError(written) != 0U) {
    std::abort();
  }
  return written;
}

terrain::Result<void> decompress(std::span<const std::byte> frame, std::uint8_t* out, std::size_t n,
                                 std::string_view what) {
  const std::size_t decoded = ZSTD_decompressDCtx(decompressionContext(), out, n, frame.data(), frame.size());
  if (ZSTD_isError(decoded) != 0U) {
    return terrain::fail(std::string(what) + ": the " + std::to_string(frame.size()) +
                         "-byte zstd frame is damaged: " + ZSTD_getErrorName(decoded));
  }
  if (decoded != n) {
    return terrain::fail(std::string(what) + ": the " + std::to_string(frame.size()) + "-byte zstd frame decodes to " +
                         std::to_string(decoded) + " bytes, " + std::to_string(n) + " expected");
  }
  return {};
}

} // namespace

const Codec& zstdCodec() {
  static const GeneralCompressorCodec codec(CodecId::zstd, "zstd", {"frame", bound, compress, decompress});
  return codec;
}

} // namespace parallel::codecs
