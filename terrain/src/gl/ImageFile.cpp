#include <terrain/gl/ImageFile.h>

#include <terrain/Process.h>

#define STB_IMAGE_WRITE_STATIC // private to this file: data-tools has its own copy
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>

#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb/stb_image.h>

#include <cstdio>
#include <filesystem>
#include <unistd.h>

namespace terrain::gl {

Result<void> writePng(const Image& image, const std::string& path) {
  if (image.width <= 0 || image.height <= 0 || image.rgba.size() != std::size_t(image.width) * image.height * 4) {
    return fail(path + ": no image to write");
  }
  // Encoded in memory, then written with every write checked (stb's file
  // writer does not report a full disk) under a temporary name and renamed.
  std::vector<unsigned char> png;
  auto append = [](void* context, void* data, int size) {
    auto* out = static_cast<std::vector<unsigned char>*>(context);
    out->insert(out->end(), static_cast<unsigned char*>(data), static_cast<unsigned char*>(data) + size);
  };
  // Images are top row first, as PNG is.
  if (stbi_write_png_to_func(append, &png, image.width, image.height, 4, image.rgba.data(), image.width * 4) == 0) {
    return fail(path + ": cannot encode the PNG");
  }
  return writeFileAtomically(path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

Result<Image> readPng(const std::string& path) {
  int w = 0, h = 0, channels = 0;
  stbi_uc* pixels = stbi_load(path.c_str(), &w, &h, &channels, 4);
  if (pixels == nullptr) {
    return fail(path + ": cannot read as PNG (" + std::string(stbi_failure_reason()) + ")");
  }
  Image image;
  image.width = w;
  image.height = h;
  image.rgba.assign(pixels, pixels + std::size_t(w) * std::size_t(h) * 4);
  stbi_image_free(pixels);
  return image;
}

} // namespace terrain::gl
