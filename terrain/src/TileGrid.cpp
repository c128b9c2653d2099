#include <terrain/TileGrid.h>

namespace terrain {

std::string TileKey::str() const { return std::to_string(level) + "/" + std::to_string(x) + "/" + std::to_string(y); }

std::uint64_t mortonCode(std::uint32_t x, std::uint32_t y) {
  auto spread = [](std::uint64_t v) {
    v &= 0xffffffffULL;
    v = (v | (v << 16)) & 0x0000ffff0000ffffULL;
    v = (v | (v << 8)) & 0x00ff00ff00ff00ffULL;
    v = (v | (v << 4)) & 0x0f0f0f0f0f0f0f0fULL;
    v = (v | (v << 2)) & 0x3333333333333333ULL;
    v = (v | (v << 1)) & 0x5555555555555555ULL;
    return v;
  };
  return spread(x) | (spread(y) << 1);
}

int TileGrid::levelsFor(int width, int height, int tileSize) {
  const std::int64_t span = std::max(width, height) - 1;
  int levels = 1;
  while (std::int64_t{tileSize} << (levels - 1) < span) {
    ++levels;
  }
  return levels;
}

std::int64_t TileGrid::tileCount() const {
  std::int64_t n = 0;
  for (int l = 0; l < levels; ++l) {
    n += std::int64_t{tilesX(l)} * tilesY(l);
  }
  return n;
}

} // namespace terrain
