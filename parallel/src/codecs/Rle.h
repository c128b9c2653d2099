#pragma once
// Run-length coding shared by the codecs: runs of bytes (colour, YUV and
// depth planes) and runs of 64-bit words (rle64's pixel pairs).
//
// A stream is a sequence of tokens, each a LEB128 varint v followed by data:
// v = (count - 1) << 1 | repeat. A repeat token carries one element, repeated
// count times; a literal token carries count elements. A stream has no
// length of its own: the reader knows how many elements it decodes to and
// stops there, so streams follow one another without framing.

#include <terrain/Result.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace parallel::codecs {

// Appends the runs of n bytes (runs of at least 3 are coded as repeats).
void appendByteRuns(const std::uint8_t* in, std::size_t n, std::vector<std::byte>& out);
// Appends the runs of n 64-bit words read from in (8 * n bytes, any alignment).
void appendWordRuns(const std::uint8_t* in, std::size_t n, std::vector<std::byte>& out);

// Reads one stream from the front of `in` that decodes to exactly out.size()
// bytes (readWordRuns: `words` words, 8 * words bytes at out) and drops the
// bytes it read from `in`. Damaged or short input is an error naming `what`;
// nothing is written past the output.
terrain::Result<void> readByteRuns(std::span<const std::byte>& in, std::span<std::uint8_t> out, std::string_view what);
terrain::Result<void> readWordRuns(std::span<const std::byte>& in, std::uint8_t* out, std::size_t words,
                                   std::string_view what);

// The runs of 4 byte planes of n bytes each, one after the other (planes:
// 4 * n bytes); a read error names the plane: "<what> plane 2".
void appendPlaneRuns(const std::uint8_t* planes, std::size_t n, std::vector<std::byte>& out);
terrain::Result<void> readPlaneRuns(std::span<const std::byte>& in, std::uint8_t* planes, std::size_t n,
                                    std::string_view what);

} // namespace parallel::codecs
