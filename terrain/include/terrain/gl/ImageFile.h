#pragma once
// Writing rendered frames as PNG (stb_image_write), through a temporary
// name renamed when complete.

#include <terrain/Result.h>
#include <terrain/gl/TerrainRenderer.h>

#include <string>

namespace terrain::gl {

Result<void> writePng(const Image& image, const std::string& path);
// Reads a PNG as RGBA (reference frames to compare with).
Result<Image> readPng(const std::string& path);

} // namespace terrain::gl
