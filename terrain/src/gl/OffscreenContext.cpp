#include "Contexts.h"

#include <nlohmann/json.hpp>

#include <array>

namespace terrain::gl {

namespace {

constexpr std::array<std::string_view, 3> kApiNames = {"osmesa", "egl", "auto"};

std::string glString(const Functions& gl, GLenum name) {
  const auto* s = gl.GetString(name);
  return s != nullptr ? reinterpret_cast<const char*>(s) : "";
}

} // namespace

std::string_view contextApiName(ContextApi api) { return kApiNames[static_cast<std::size_t>(api)]; }

Result<ContextApi> parseContextApi(std::string_view name) {
  for (std::size_t k = 0; k < kApiNames.size(); ++k) {
    if (name == kApiNames[k]) {
      return static_cast<ContextApi>(k);
    }
  }
  return fail("expected osmesa, egl or auto, got \"" + std::string(name) + "\"");
}

std::string ContextInfo::describe() const {
  std::string where = api;
  if (platform == "device") {
    where += " (device " + std::to_string(gpu) + " of " + std::to_string(hardwareDevices) +
             (device.empty() ? "" : ", " + device) + ")";
  } else if (platform == "surfaceless") {
    where += " (Mesa surfaceless)";
  }
  return where + ": " + renderer + ", " + vendor + ", OpenGL " + version;
}

std::string ContextInfo::json() const {
  nlohmann::ordered_json j;
  j["api"] = api;
  j["platform"] = platform;
  j["device"] = device;
  j["gpu"] = gpu;
  j["hardware_devices"] = hardwareDevices;
  j["vendor"] = vendor;
  j["renderer"] = renderer;
  j["version"] = version;
  j["note"] = note;
  j["summary"] = describe();
  return j.dump();
}

Result<void> OffscreenContext::loadFunctions(ProcLoader loader) {
  auto functions = Functions::load(loader);
  if (!functions) {
    return fail(functions.error());
  }
  gl_ = *functions;
  info_.vendor = glString(gl_, GL_VENDOR);
  info_.renderer = glString(gl_, GL_RENDERER);
  info_.version = glString(gl_, GL_VERSION);
  return {};
}

Result<std::unique_ptr<OffscreenContext>> OffscreenContext::create(int width, int height,
                                                                   const ContextOptions& options) {
  if (width < 1 || height < 1) {
    return fail("offscreen context: the frame size must be at least 1x1, got " + std::to_string(width) + "x" +
                std::to_string(height));
  }
  if (options.gpu < 0) {
    return fail("offscreen context: the GPU index must be 0 or more, got " + std::to_string(options.gpu));
  }
  switch (options.api) {
  case ContextApi::OsMesa: return createOsMesaContext(width, height);
  case ContextApi::Egl: return createEglContext(options.gpu, false);
  case ContextApi::Auto: break;
  }
  auto egl = createEglContext(options.gpu, true);
  if (egl) {
    return egl;
  }
  auto osmesa = createOsMesaContext(width, height);
  if (!osmesa) {
    return fail(osmesa.error() + " (after " + egl.error() + ")");
  }
  (*osmesa)->info_.note = "auto: " + egl.error() + "; using OSMesa";
  return osmesa;
}

} // namespace terrain::gl
