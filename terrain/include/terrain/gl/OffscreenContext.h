#pragma once
// A headless OpenGL 4.5 core context, from one of two backends behind one
// interface:
//
//   osmesa  Mesa's CPU rasteriser (llvmpipe) through libOSMesa: every machine.
//   egl     EGL with no window and no X server (libEGL, opened at run time):
//           an EGL device with a hardware renderer (EGL_EXT_platform_device,
//           as NVIDIA's driver and Mesa offer), picked by index; without one,
//           Mesa's surfaceless platform (llvmpipe).
//   auto    egl on a hardware device if there is one, else osmesa (the
//           context's note says why).
//
// The renderer draws into its own framebuffer object, so a context only has
// to be current: nothing above this header knows which backend it has. The
// GL entry points come from the backend's own lookup (OSMesaGetProcAddress,
// eglGetProcAddress), never from a linked libGL. One thread creates, uses and
// destroys a context; GL objects made in it must be deleted before it is.

#include <terrain/Result.h>
#include <terrain/gl/GlFunctions.h>

#include <memory>
#include <string>
#include <string_view>

namespace terrain::gl {

enum class ContextApi { OsMesa, Egl, Auto };

std::string_view contextApiName(ContextApi api);           // "osmesa", "egl", "auto"
Result<ContextApi> parseContextApi(std::string_view name); // refuses other names, listing the valid ones

// Which backend and GPU create() asks for.
struct ContextOptions {
  ContextApi api = ContextApi::OsMesa; // which backend (above); the tools default to auto
  int gpu = 0;                         // egl: index among the hardware EGL devices, modulo their count (>= 0)
};

// What a context is, for the start-up line and the run's statistics.
struct ContextInfo {
  std::string api;         // "osmesa" or "egl"
  std::string platform;    // "osmesa", "device" (EGL_EXT_platform_device) or "surfaceless" (Mesa)
  std::string device;      // egl device: its DRM node or driver name ("" when it has none)
  int gpu = -1;            // egl device: its index among the hardware devices (-1: none)
  int hardwareDevices = 0; // hardware EGL devices found (0 when EGL was not tried or has none)
  std::string vendor;      // GL_VENDOR
  std::string renderer;    // GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  std::string version;     // GL_VERSION
  std::string note;        // why this backend: auto's fallback, egl's surfaceless; "" when as asked

  std::string describe() const; // one line: "egl (device 0 of 1, /dev/dri/renderD128): NVIDIA ..., 4.5 ..."
  std::string json() const;     // one JSON object of the fields above, and "summary": describe()
};

class OffscreenContext {
public:
  // A context current on the calling thread. `width` x `height` is the
  // largest frame it is used for (OSMesa needs a buffer that size).
  static Result<std::unique_ptr<OffscreenContext>> create(int width, int height, const ContextOptions& options = {});
  virtual ~OffscreenContext() = default;
  OffscreenContext(const OffscreenContext&) = delete;
  OffscreenContext& operator=(const OffscreenContext&) = delete;

  const Functions& gl() const { return gl_; }
  const ContextInfo& info() const { return info_; }
  const std::string& renderer() const { return info_.renderer; }

protected:
  OffscreenContext() = default;
  // Loads the entry points through `loader` and reads the GL strings into info_.
  Result<void> loadFunctions(ProcLoader loader);

  Functions gl_;
  ContextInfo info_;
};

} // namespace terrain::gl
