#include <terrain/Image.h>

#include <algorithm>
#include <cmath>

namespace terrain {

ImageError imageError(const Image& a, const Image& b) {
  ImageError e;
  const std::size_t n = std::min(a.rgba.size(), b.rgba.size()) / 4;
  e.pixels = std::max(a.pixels(), b.pixels());
  double sum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    bool differs = false;
    for (std::size_t c = 0; c < 3; ++c) {
      const double d = double(a.rgba[4 * i + c]) - double(b.rgba[4 * i + c]);
      sum += d * d;
      differs = differs || d != 0;
    }
    e.differing += differs ? 1 : 0;
  }
  e.differing += e.pixels - n; // a size mismatch differs everywhere it does not overlap
  e.rmse = std::sqrt(sum / double(std::max<std::size_t>(3 * n, 1)));
  e.psnr = e.rmse > 0 ? 20.0 * std::log10(255.0 / e.rmse) : 99.0;
  return e;
}

} // namespace terrain
