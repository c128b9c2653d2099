#pragma once
// An OSMesa OpenGL 4.5 core context for headless rendering (llvmpipe). The
// renderer draws into its own framebuffer object; the OSMesa buffer is only
// what the context needs to be made current. One thread uses a context.

#include <terrain/Result.h>
#include <terrain/gl/GlFunctions.h>

#include <memory>
#include <string>
#include <vector>

namespace terrain::gl {

class OffscreenContext {
public:
  static Result<std::unique_ptr<OffscreenContext>> create(int width, int height);
  ~OffscreenContext();
  OffscreenContext(const OffscreenContext&) = delete;
  OffscreenContext& operator=(const OffscreenContext&) = delete;

  const Functions& gl() const { return gl_; }
  std::string renderer() const; // GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"

private:
  OffscreenContext() = default;
  void* context_ = nullptr; // OSMesaContext
  std::vector<unsigned char> buffer_;
  Functions gl_;
};

} // namespace terrain::gl
