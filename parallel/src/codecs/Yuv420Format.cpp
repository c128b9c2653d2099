#include "Yuv420Format.h"

#include "DepthCoder.h"
#include "Planes.h"
#include "Rle.h"

#include <algorithm>
#include <cstring>
#include <string>

namespace parallel::codecs {

namespace {

constexpr std::uint8_t alphaConstant = 0;
constexpr std::uint8_t alphaPlane = 1;

// Chroma of one pixel times 256, offset to be positive: [128, 65408].
inline std::uint32_t chromaU(int r, int g, int b) { return std::uint32_t(-43 * r - 85 * g + 128 * b + 32768); }
inline std::uint32_t chromaV(int r, int g, int b) { return std::uint32_t(128 * r - 107 * g - 21 * b + 32768); }

// The rounded mean of `count` scaled chroma values, as a byte.
inline std::uint8_t meanChroma(std::uint32_t sum, std::uint32_t count) {
  return count == 0 ? std::uint8_t{128}
                    : std::uint8_t(std::min<std::uint32_t>((sum + 128 * count) / (256 * count), 255));
}

inline std::uint8_t clampByte(int v) { return std::uint8_t(std::clamp(v, 0, 255)); }

void appendPlane(const std::uint8_t* plane, std::size_t n, bool runs, std::vector<std::byte>& out) {
  if (runs) {
    appendByteRuns(plane, n, out);
  } else {
    appendRaw(plane, n, out);
  }
}

// Points plane at n bytes from the front of `in`: in place when raw, else decoded into `buffer`.
terrain::Result<void> readPlane(std::span<const std::byte>& in, std::size_t n, bool runs, std::uint8_t* buffer,
                                const std::uint8_t*& plane, std::string_view what) {
  if (runs) {
    plane = buffer;
    return readByteRuns(in, {buffer, n}, what);
  }
  if (in.size() < n) {
    return terrain::fail(std::string(what) + ": " + std::to_string(n) + " bytes expected, " +
                         std::to_string(in.size()) + " left");
  }
  plane = reinterpret_cast<const std::uint8_t*>(in.data());
  in = in.subspan(n);
  return {};
}

} // namespace

void Yuv420Codec::encode(const PixelRegion& region, std::array<std::uint8_t, 4> background,
                         std::vector<std::byte>& out) const {
  const bool runLengthPlanes = runLengthPlanes_;
  const std::size_t n = pixelCount(region.rect);
  if (n == 0) {
    return;
  }
  const std::size_t w = rowLength(region.rect);
  const std::size_t h = n / w;
  const std::size_t bw = (w + 1) / 2;
  const std::size_t m = bw * ((h + 1) / 2);
  const bool withDepth = region.hasDepth();
  std::uint8_t* const mask = scratch(Scratch::planes2, 3 * n + 2 * m + (n + 7) / 8);
  std::uint8_t* const alpha = mask + n;
  std::uint8_t* const yPlane = alpha + n;
  std::uint8_t* const uPlane = yPlane + n;
  std::uint8_t* const vPlane = uPlane + m;
  const std::uint8_t* rgba = region.rgba.data();

  std::uint32_t bg;
  std::memcpy(&bg, background.data(), 4);
  int commonAlpha = -1; // -1: no drawn pixel yet; 256: alphas differ
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t pixel;
    std::memcpy(&pixel, rgba + 4 * i, 4);
    mask[i] = withDepth ? std::uint8_t(region.depth[i] == 0.0f) : std::uint8_t(pixel == bg);
    alpha[i] = mask[i] != 0 ? std::uint8_t{0} : rgba[4 * i + 3];
    if (mask[i] == 0 && commonAlpha != alpha[i]) {
      commonAlpha = commonAlpha == -1 ? alpha[i] : 256;
    }
  }

  // Y per pixel; U and V summed per block over drawn pixels, one block row at a time.
  std::vector<std::uint32_t> sums(3 * bw, 0);
  for (std::size_t y = 0; y < h; ++y) {
    const std::size_t row = y * w;
    for (std::size_t x = 0; x < w; ++x) {
      const std::size_t i = row + x;
      if (mask[i] != 0) {
        yPlane[i] = 0;
        continue;
      }
      const int r = rgba[4 * i];
      const int g = rgba[4 * i + 1];
      const int b = rgba[4 * i + 2];
      yPlane[i] = std::uint8_t((77 * r + 150 * g + 29 * b + 128) >> 8);
      std::uint32_t* s = &sums[3 * (x / 2)];
      s[0] += chromaU(r, g, b);
      s[1] += chromaV(r, g, b);
      s[2] += 1;
    }
    if (y % 2 == 1 || y + 1 == h) {
      const std::size_t blockRow = (y / 2) * bw;
      for (std::size_t bx = 0; bx < bw; ++bx) {
        const std::uint32_t* s = &sums[3 * bx];
        uPlane[blockRow + bx] = meanChroma(s[0], s[2]);
        vPlane[blockRow + bx] = meanChroma(s[1], s[2]);
      }
      std::fill(sums.begin(), sums.end(), 0U);
    }
  }

  const bool constantAlpha = commonAlpha <= 255;
  appendRaw(background.data(), 4, out);
  const std::uint8_t header[2] = {constantAlpha ? alphaConstant : alphaPlane,
                                  std::uint8_t(constantAlpha && commonAlpha >= 0 ? commonAlpha : 0)};
  appendRaw(header, 2, out);
  if (withDepth) {
    appendDepth(region.depth, w, out);
  } else {
    std::uint8_t* const bits = vPlane + m;
    std::memset(bits, 0, (n + 7) / 8);
    for (std::size_t i = 0; i < n; ++i) {
      bits[i / 8] = std::uint8_t(bits[i / 8] | (mask[i] << (i % 8)));
    }
    appendByteRuns(bits, (n + 7) / 8, out);
  }
  if (!constantAlpha) {
    appendByteRuns(alpha, n, out);
  }
  appendPlane(yPlane, n, runLengthPlanes, out);
  appendPlane(uPlane, m, runLengthPlanes, out);
  appendPlane(vPlane, m, runLengthPlanes, out);
}

terrain::Result<void> Yuv420Codec::decode(std::span<const std::byte> payload, PixelRegion& region,
                                          bool withDepth) const {
  const bool runLengthPlanes = runLengthPlanes_;
  const std::string_view codec = name();
  const std::size_t n = pixelCount(region.rect);
  if (n == 0) {
    return checkEmptyPayload(codec, payload);
  }
  const std::size_t w = rowLength(region.rect);
  const std::size_t h = n / w;
  const std::size_t bw = (w + 1) / 2;
  const std::size_t m = bw * ((h + 1) / 2);
  sizeRegion(region, withDepth);
  std::span<const std::byte> in = payload;

  std::uint8_t header[6];
  if (auto read = readRaw(in, header, 6, "header"); !read) {
    return codecError(codec, read.error());
  }
  if (header[4] > alphaPlane || (header[4] == alphaPlane && header[5] != 0)) {
    return codecError(codec, "alpha mode " + std::to_string(header[4]) + " with alpha " + std::to_string(header[5]) +
                                 " (modes: 0 one alpha, 1 a plane with 0)");
  }
  const bool constantAlpha = header[4] == alphaConstant;

  std::uint8_t* const mask = scratch(Scratch::planes2, 3 * n + 2 * m);
  std::uint8_t* const alphaBuffer = mask + n;
  std::uint8_t* const yBuffer = alphaBuffer + n;
  std::uint8_t* const uBuffer = yBuffer + n;
  std::uint8_t* const vBuffer = uBuffer + m;
  if (withDepth) {
    if (auto depth = readDepth(in, region.depth, w, codec); !depth) {
      return depth;
    }
    for (std::size_t i = 0; i < n; ++i) {
      mask[i] = std::uint8_t(region.depth[i] == 0.0f);
    }
  } else {
    // The bitmap goes to the Y buffer's front (Y is read after it).
    std::uint8_t* bits = yBuffer;
    if (auto read = readByteRuns(in, {bits, (n + 7) / 8}, "background mask"); !read) {
      return codecError(codec, read.error());
    }
    for (std::size_t i = 0; i < n; ++i) {
      mask[i] = std::uint8_t((bits[i / 8] >> (i % 8)) & 1U);
    }
  }
  if (constantAlpha) {
    std::memset(alphaBuffer, header[5], n);
  } else if (auto read = readByteRuns(in, {alphaBuffer, n}, "alpha plane"); !read) {
    return codecError(codec, read.error());
  }
  const std::uint8_t* yPlane = nullptr;
  const std::uint8_t* uPlane = nullptr;
  const std::uint8_t* vPlane = nullptr;
  if (auto read = readPlane(in, n, runLengthPlanes, yBuffer, yPlane, "Y plane"); !read) {
    return codecError(codec, read.error());
  }
  if (auto read = readPlane(in, m, runLengthPlanes, uBuffer, uPlane, "U plane"); !read) {
    return codecError(codec, read.error());
  }
  if (auto read = readPlane(in, m, runLengthPlanes, vBuffer, vPlane, "V plane"); !read) {
    return codecError(codec, read.error());
  }
  if (auto rest = checkFullyRead(codec, in, payload.size()); !rest) {
    return rest;
  }

  std::uint8_t* rgba = region.rgba.data();
  std::vector<int> deltas(3 * bw);
  for (std::size_t y = 0; y < h; ++y) {
    if (y % 2 == 0) {
      const std::size_t blockRow = (y / 2) * bw;
      for (std::size_t bx = 0; bx < bw; ++bx) {
        const int cu = int(uPlane[blockRow + bx]) - 128;
        const int cv = int(vPlane[blockRow + bx]) - 128;
        deltas[3 * bx] = (359 * cv + 128) >> 8;
        deltas[3 * bx + 1] = (88 * cu + 183 * cv + 128) >> 8;
        deltas[3 * bx + 2] = (454 * cu + 128) >> 8;
      }
    }
    const std::size_t row = y * w;
    for (std::size_t x = 0; x < w; ++x) {
      const std::size_t i = row + x;
      std::uint8_t* p = rgba + 4 * i;
      if (mask[i] != 0) {
        std::memcpy(p, header, 4);
        continue;
      }
      const int luma = yPlane[i];
      const int* d = &deltas[3 * (x / 2)];
      p[0] = clampByte(luma + d[0]);
      p[1] = clampByte(luma - d[1]);
      p[2] = clampByte(luma + d[2]);
      p[3] = alphaBuffer[i];
    }
  }
  return {};
}

} // namespace parallel::codecs
