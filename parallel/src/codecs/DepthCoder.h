#pragma once
// The lossless depth coder of the RLE and YUV codecs.
//
// Reversed-Z depth of a planar triangle is affine in screen space, so each
// value's float bits are predicted from its two left neighbours (2a - b;
// the left one alone next to the sky, where a neighbour is 0, and the one
// above at the start of a row). The zigzagged residuals are split into 4 byte
// planes, low byte first, each run-length coded (Rle.h): the high planes are
// almost all zero on terrain and the sky is one run.

#include <terrain/Result.h>

#include <cstddef>
#include <span>
#include <string_view>
#include <vector>

namespace parallel::codecs {

// Appends the code of the depth of a region `width` pixels wide (depth.size()
// a multiple of width).
void appendDepth(std::span<const float> depth, std::size_t width, std::vector<std::byte>& out);

// Reads the code of depth.size() values from the front of `in`, dropping what
// it read. The values decoded are whatever the code says (the caller checks
// them: >= 0, not NaN).
terrain::Result<void> readDepth(std::span<const std::byte>& in, std::span<float> depth, std::size_t width,
                                std::string_view codec);

} // namespace parallel::codecs
