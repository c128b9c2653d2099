#pragma once
// What TerrainRenderer's source files share (internal).

#include <cstdint>

namespace terrain::gl {

// The key of the shared index buffer of a vx x vy tile.
inline std::uint64_t shapeKey(int vx, int vy) { return std::uint64_t(std::uint32_t(vx)) << 32 | std::uint32_t(vy); }

// Bytes of the shared index buffer of a vx x vy tile (16-bit indices when its vertices allow).
inline std::uint64_t indexBytes(int vx, int vy) {
  const std::uint64_t vertices = std::uint64_t(vx) * vy + 2ull * (vx + vy - 2);
  const std::uint64_t indices = 6ull * (vx - 1) * (vy - 1) + 6ull * 2 * (vx + vy - 2);
  return indices * (vertices <= 0xFFFFu ? 2 : 4);
}

} // namespace terrain::gl
