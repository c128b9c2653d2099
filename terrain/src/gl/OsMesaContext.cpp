#include "Contexts.h"

#include <GL/osmesa.h>

#include <vector>

namespace terrain::gl {

namespace {

void* lookup(const char* name) { return reinterpret_cast<void*>(OSMesaGetProcAddress(name)); }

// OSMesa draws into a buffer in RAM; the renderer's FBO is drawn into
// instead, but the context needs the buffer to be made current.
class OsMesaContext final : public OffscreenContext {
public:
  static Result<std::unique_ptr<OffscreenContext>> create(int width, int height) {
    const int attribs[] = {OSMESA_FORMAT,
                           OSMESA_RGBA,
                           OSMESA_DEPTH_BITS,
                           0,
                           OSMESA_PROFILE,
                           OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION,
                           4,
                           OSMESA_CONTEXT_MINOR_VERSION,
                           5,
                           0};
    std::unique_ptr<OsMesaContext> c(new OsMesaContext());
    c->context_ = OSMesaCreateContextAttribs(attribs, nullptr);
    if (c->context_ == nullptr) {
      return fail("OSMesa: cannot create an OpenGL 4.5 core context");
    }
    c->buffer_.resize(std::size_t(width) * std::size_t(height) * 4);
    if (OSMesaMakeCurrent(c->context_, c->buffer_.data(), GL_UNSIGNED_BYTE, width, height) == 0) {
      return fail("OSMesa: cannot make the context current at " + std::to_string(width) + "x" + std::to_string(height));
    }
    if (auto loaded = c->loadFunctions(lookup); !loaded) {
      return fail("OSMesa: " + loaded.error());
    }
    c->info_.api = "osmesa";
    c->info_.platform = "osmesa";
    return std::unique_ptr<OffscreenContext>(std::move(c));
  }

  ~OsMesaContext() override {
    if (context_ != nullptr) {
      OSMesaDestroyContext(context_);
    }
  }
  OsMesaContext(const OsMesaContext&) = delete;
  OsMesaContext& operator=(const OsMesaContext&) = delete;

private:
  OsMesaContext() = default;
  OSMesaContext context_ = nullptr;
  std::vector<unsigned char> buffer_;
};

} // namespace

Result<std::unique_ptr<OffscreenContext>> createOsMesaContext(int width, int height) {
  return OsMesaContext::create(width, height);
}

} // namespace terrain::gl
