#pragma once
// The backends behind OffscreenContext::create, one per file.

#include <terrain/gl/OffscreenContext.h>

namespace terrain::gl {

// libOSMesa (llvmpipe).
Result<std::unique_ptr<OffscreenContext>> createOsMesaContext(int width, int height);

// EGL without a window: the hardware device `gpu` (modulo their count) on
// EGL_EXT_platform_device; with none, Mesa's surfaceless platform unless
// `hardwareOnly`. The error names what is missing (the library, the
// extensions, a device, a 4.5 core context).
Result<std::unique_ptr<OffscreenContext>> createEglContext(int gpu, bool hardwareOnly);

} // namespace terrain::gl
