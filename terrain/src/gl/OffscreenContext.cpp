#include <terrain/gl/OffscreenContext.h>

#include <GL/osmesa.h>

namespace terrain::gl {

namespace {

void* lookup(const char* name) { return reinterpret_cast<void*>(OSMesaGetProcAddress(name)); }

} // namespace

Result<std::unique_ptr<OffscreenContext>> OffscreenContext::create(int width, int height) {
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
  std::unique_ptr<OffscreenContext> c(new OffscreenContext());
  c->context_ = OSMesaCreateContextAttribs(attribs, nullptr);
  if (c->context_ == nullptr) {
    return fail("OSMesa: cannot create an OpenGL 4.5 core context");
  }
  c->buffer_.resize(std::size_t(width) * height * 4);
  if (OSMesaMakeCurrent(static_cast<OSMesaContext>(c->context_), c->buffer_.data(), GL_UNSIGNED_BYTE, width, height) ==
      0) {
    return fail("OSMesa: cannot make the context current at " + std::to_string(width) + "x" + std::to_string(height));
  }
  auto functions = Functions::load(lookup);
  if (!functions) {
    return fail("OSMesa: " + functions.error());
  }
  c->gl_ = *functions;
  return c;
}

OffscreenContext::~OffscreenContext() {
  if (context_ != nullptr) {
    OSMesaDestroyContext(static_cast<OSMesaContext>(context_));
  }
}

std::string OffscreenContext::renderer() const {
  const auto* s = gl_.GetString(GL_RENDERER);
  return s != nullptr ? reinterpret_cast<const char*>(s) : "";
}

} // namespace terrain::gl
