#pragma once
// A rendered frame, GL-free: colour and, optionally, depth, top row first
// (the row order of ScreenRect, PNG and every image that travels between
// ranks; the GL read-back flips GL's bottom-up rows once).

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace terrain {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba; // width * height * 4, top row first
  std::vector<float> depth;       // empty, or width * height; reversed-Z: 1 near, 0 at infinity and for the sky
  std::size_t pixels() const { return std::size_t(width) * std::size_t(height); }
};

// Image error of `a` against the reference `b` (same size), over RGB.
struct ImageError {
  double rmse = 0;           // 8-bit units
  double psnr = 99;          // dB (99: identical)
  std::size_t differing = 0; // pixels whose RGB differs at all
  std::size_t pixels = 0;
  double differingShare() const { return pixels > 0 ? double(differing) / double(pixels) : 0.0; }
};
ImageError imageError(const Image& a, const Image& b);

} // namespace terrain
