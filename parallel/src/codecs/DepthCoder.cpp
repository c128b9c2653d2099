#include "DepthCoder.h"

#include "Planes.h"
#include "Rle.h"

#include <bit>
#include <cstdint>
#include <cstring>

namespace parallel::codecs {

namespace {

// The prediction of value i (row x, column x) from the values before it.
inline std::uint32_t predict(const float* depth, std::size_t i, std::size_t x, std::size_t width) {
  if (x == 0) {
    return i >= width ? std::bit_cast<std::uint32_t>(depth[i - width]) : 0;
  }
  const auto a = std::bit_cast<std::uint32_t>(depth[i - 1]);
  if (x == 1) {
    return a;
  }
  const auto b = std::bit_cast<std::uint32_t>(depth[i - 2]);
  return a != 0 && b != 0 ? 2 * a - b : a;
}

inline std::uint32_t zigzag(std::uint32_t residual) { return (residual << 1) ^ std::uint32_t(-(residual >> 31)); }
inline std::uint32_t unzigzag(std::uint32_t z) { return (z >> 1) ^ std::uint32_t(-(z & 1)); }

} // namespace

void appendDepth(std::span<const float> depth, std::size_t width, std::vector<std::byte>& out) {
  const std::size_t n = depth.size();
  if (n == 0) {
    return;
  }
  std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
  std::size_t x = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t z = zigzag(std::bit_cast<std::uint32_t>(depth[i]) - predict(depth.data(), i, x, width));
    planes[i] = std::uint8_t(z);
    planes[n + i] = std::uint8_t(z >> 8);
    planes[2 * n + i] = std::uint8_t(z >> 16);
    planes[3 * n + i] = std::uint8_t(z >> 24);
    if (++x == width) {
      x = 0;
    }
  }
  appendPlaneRuns(planes, n, out);
}

terrain::Result<void> readDepth(std::span<const std::byte>& in, std::span<float> depth, std::size_t width,
                                std::string_view codec) {
  const std::size_t n = depth.size();
  if (n == 0) {
    return {};
  }
  std::uint8_t* planes = scratch(Scratch::planes, 4 * n);
  if (auto read = readPlaneRuns(in, planes, n, "depth"); !read) {
    return codecError(codec, read.error());
  }
  std::size_t x = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t z = std::uint32_t(planes[i]) | std::uint32_t(planes[n + i]) << 8 |
                            std::uint32_t(planes[2 * n + i]) << 16 | std::uint32_t(planes[3 * n + i]) << 24;
    depth[i] = std::bit_cast<float>(unzigzag(z) + predict(depth.data(), i, x, width));
    if (++x == width) {
      x = 0;
    }
  }
  return {};
}

} // namespace parallel::codecs
