#include <terrain/gl/Shading.h>

#include <algorithm>
#include <cmath>

namespace terrain::gl {

namespace {

Rgb mix(const Rgb& a, const Rgb& b, float t) {
  return {a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t};
}

std::uint32_t unorm8(float v) { return std::uint32_t(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)); }

} // namespace

Rgb rampColour(float t) {
  constexpr Rgb c0 = {0.18f, 0.42f, 0.20f}, c1 = {0.47f, 0.60f, 0.30f}, c2 = {0.62f, 0.50f, 0.32f};
  constexpr Rgb c3 = {0.52f, 0.45f, 0.42f}, c4 = {0.96f, 0.96f, 0.98f};
  if (t < 0.25f) {
    return mix(c0, c1, t / 0.25f);
  }
  if (t < 0.5f) {
    return mix(c1, c2, (t - 0.25f) / 0.25f);
  }
  if (t < 0.8f) {
    return mix(c2, c3, (t - 0.5f) / 0.3f);
  }
  return mix(c3, c4, (t - 0.8f) / 0.2f);
}

float sunLight(float nx, float ny, float nz) {
  static const float inverse = 1.0f / std::sqrt(kSun[0] * kSun[0] + kSun[1] * kSun[1] + kSun[2] * kSun[2]);
  return 0.3f + 0.7f * std::max((nx * kSun[0] + ny * kSun[1] + nz * kSun[2]) * inverse, 0.0f);
}

std::vector<std::uint32_t> shadeSamples(const MeshBuilder::Mesh& mesh, int validX, int validY, float minHeight,
                                        float maxHeight) {
  const std::size_t n = std::size_t(validX) * std::size_t(validY);
  std::vector<std::uint32_t> texels(n);
  const float lo = std::max(minHeight, 0.0f), scale = 1.0f / std::max(maxHeight - lo, 1.0f);
  for (std::size_t i = 0; i < n && i < mesh.vertices.size(); ++i) {
    const MeshBuilder::Vertex& v = mesh.vertices[i];
    const glm::vec3 normal = MeshBuilder::unpackNormal(v.normal);
    const float length = std::sqrt(normal.x * normal.x + normal.y * normal.y + normal.z * normal.z);
    const float light = length > 0.0f ? sunLight(normal.x / length, normal.y / length, normal.z / length) : 0.3f;
    const Rgb base = v.height <= 0.0f ? kWater : rampColour(std::clamp((v.height - lo) * scale, 0.0f, 1.0f));
    texels[i] =
        unorm8(base[0] * light) | unorm8(base[1] * light) << 8 | unorm8(base[2] * light) << 16 | unorm8(light) << 24;
  }
  return texels;
}

} // namespace terrain::gl
