// The EGL backend. libEGL (libglvnd's, from libegl-dev) is opened at run
// time, not linked: the binary then runs where no EGL library exists, and no
// second library exporting GL symbols sits beside libOSMesa.

#include "Contexts.h"

#define EGL_EGL_PROTOTYPES 0
#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <dlfcn.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <vector>

namespace terrain::gl {

namespace {

constexpr const char* kLibrary = "libEGL.so.1";

// The EGL entry points used, resolved once per process.
struct Egl {
  PFNEGLGETPROCADDRESSPROC GetProcAddress = nullptr;
  PFNEGLGETERRORPROC GetError = nullptr;
  PFNEGLQUERYSTRINGPROC QueryString = nullptr;
  PFNEGLINITIALIZEPROC Initialize = nullptr;
  PFNEGLTERMINATEPROC Terminate = nullptr;
  PFNEGLBINDAPIPROC BindAPI = nullptr;
  PFNEGLCHOOSECONFIGPROC ChooseConfig = nullptr;
  PFNEGLCREATECONTEXTPROC CreateContext = nullptr;
  PFNEGLDESTROYCONTEXTPROC DestroyContext = nullptr;
  PFNEGLCREATEPBUFFERSURFACEPROC CreatePbufferSurface = nullptr;
  PFNEGLDESTROYSURFACEPROC DestroySurface = nullptr;
  PFNEGLMAKECURRENTPROC MakeCurrent = nullptr;
  // Client extensions (EGL_EXT_platform_base, EGL_EXT_device_base).
  PFNEGLGETPLATFORMDISPLAYEXTPROC GetPlatformDisplay = nullptr;
  PFNEGLQUERYDEVICESEXTPROC QueryDevices = nullptr;
  PFNEGLQUERYDEVICESTRINGEXTPROC QueryDeviceString = nullptr;
};

const Egl* egl = nullptr; // set once by loadEgl, under its lock

void* lookup(const char* name) { return reinterpret_cast<void*>(egl->GetProcAddress(name)); }

bool hasExtension(const char* list, std::string_view name) {
  std::string_view all = list != nullptr ? list : "";
  while (!all.empty()) {
    const auto end = all.find(' ');
    if (all.substr(0, end) == name) {
      return true;
    }
    all = end == std::string_view::npos ? std::string_view() : all.substr(end + 1);
  }
  return false;
}

std::string errorName(EGLint code) {
  static const std::map<EGLint, const char*> names = {{EGL_NOT_INITIALIZED, "EGL_NOT_INITIALIZED"},
                                                      {EGL_BAD_ACCESS, "EGL_BAD_ACCESS"},
                                                      {EGL_BAD_ALLOC, "EGL_BAD_ALLOC"},
                                                      {EGL_BAD_ATTRIBUTE, "EGL_BAD_ATTRIBUTE"},
                                                      {EGL_BAD_CONFIG, "EGL_BAD_CONFIG"},
                                                      {EGL_BAD_CONTEXT, "EGL_BAD_CONTEXT"},
                                                      {EGL_BAD_CURRENT_SURFACE, "EGL_BAD_CURRENT_SURFACE"},
                                                      {EGL_BAD_DISPLAY, "EGL_BAD_DISPLAY"},
                                                      {EGL_BAD_MATCH, "EGL_BAD_MATCH"},
                                                      {EGL_BAD_NATIVE_PIXMAP, "EGL_BAD_NATIVE_PIXMAP"},
                                                      {EGL_BAD_NATIVE_WINDOW, "EGL_BAD_NATIVE_WINDOW"},
                                                      {EGL_BAD_PARAMETER, "EGL_BAD_PARAMETER"},
                                                      {EGL_BAD_SURFACE, "EGL_BAD_SURFACE"},
                                                      {EGL_CONTEXT_LOST, "EGL_CONTEXT_LOST"}};
  const auto found = names.find(code);
  return found != names.end() ? found->second : "EGL error " + std::to_string(code);
}

// Opens libEGL and resolves the core and client-extension entry points.
Result<const Egl*> loadEgl() {
  static std::mutex lock;
  static std::string error;
  const std::lock_guard hold(lock);
  if (egl != nullptr || !error.empty()) {
    return egl != nullptr ? Result<const Egl*>(egl) : fail(error);
  }
  const char* chosen = std::getenv("PARTERRA_EGL_LIBRARY");
  const std::string name = chosen != nullptr && *chosen != '\0' ? chosen : kLibrary;
  void* library = dlopen(name.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (library == nullptr) {
    const char* why = dlerror();
    error = "cannot load " + name + " (" + (why != nullptr ? why : "not found") +
            (chosen != nullptr ? "; named by PARTERRA_EGL_LIBRARY)" : "; Debian: apt-get install libegl1)");
    return fail(error);
  }
  static Egl table;
  bool complete = true;
  std::string missing;
  auto resolve = [&](auto& entry, const char* symbol) {
    entry = reinterpret_cast<std::remove_reference_t<decltype(entry)>>(dlsym(library, symbol));
    if (entry == nullptr && complete) {
      complete = false;
      missing = symbol;
    }
  };
  resolve(table.GetProcAddress, "eglGetProcAddress");
  resolve(table.GetError, "eglGetError");
  resolve(table.QueryString, "eglQueryString");
  resolve(table.Initialize, "eglInitialize");
  resolve(table.Terminate, "eglTerminate");
  resolve(table.BindAPI, "eglBindAPI");
  resolve(table.ChooseConfig, "eglChooseConfig");
  resolve(table.CreateContext, "eglCreateContext");
  resolve(table.DestroyContext, "eglDestroyContext");
  resolve(table.CreatePbufferSurface, "eglCreatePbufferSurface");
  resolve(table.DestroySurface, "eglDestroySurface");
  resolve(table.MakeCurrent, "eglMakeCurrent");
  if (!complete) {
    error = name + " has no " + missing + " (not an EGL library)";
    return fail(error);
  }
  const char* client = table.QueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (hasExtension(client, "EGL_EXT_platform_base")) {
    table.GetPlatformDisplay =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(table.GetProcAddress("eglGetPlatformDisplayEXT"));
  }
  if (hasExtension(client, "EGL_EXT_device_enumeration") || hasExtension(client, "EGL_EXT_device_base")) {
    table.QueryDevices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(table.GetProcAddress("eglQueryDevicesEXT"));
    table.QueryDeviceString =
        reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(table.GetProcAddress("eglQueryDeviceStringEXT"));
  }
  egl = &table;
  return egl;
}

// Displays are shared by every context on one device: the last context
// released terminates its display, so one context's end never ends another's.
std::mutex displayLock;
std::map<EGLDisplay, int> displayUsers;

void releaseDisplay(EGLDisplay display) {
  const std::lock_guard hold(displayLock);
  if (--displayUsers[display] == 0) {
    displayUsers.erase(display);
    egl->Terminate(display);
  }
}

struct Device {
  EGLDeviceEXT handle = nullptr;
  std::string name; // DRM node, or "" when the device has none
};

// The EGL devices whose renderer is not Mesa's software one; `software`
// counts the others.
std::vector<Device> hardwareDevices(int& software) {
  software = 0;
  std::vector<Device> found;
  EGLint count = 0;
  if (egl->QueryDevices == nullptr || egl->QueryDevices(0, nullptr, &count) == EGL_FALSE || count <= 0) {
    return found;
  }
  std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(count));
  if (egl->QueryDevices(count, devices.data(), &count) == EGL_FALSE) {
    return found;
  }
  devices.resize(static_cast<std::size_t>(std::max(count, 0)));
  for (EGLDeviceEXT d : devices) {
    const char* extensions = egl->QueryDeviceString(d, EGL_EXTENSIONS);
    if (hasExtension(extensions, "EGL_MESA_device_software")) {
      ++software;
      continue;
    }
    Device device{d, ""};
    if (hasExtension(extensions, "EGL_EXT_device_drm_render_node")) {
      const char* node = egl->QueryDeviceString(d, EGL_DRM_RENDER_NODE_FILE_EXT);
      device.name = node != nullptr ? node : "";
    }
    if (device.name.empty() && hasExtension(extensions, "EGL_EXT_device_drm")) {
      const char* node = egl->QueryDeviceString(d, EGL_DRM_DEVICE_FILE_EXT);
      device.name = node != nullptr ? node : "";
    }
    found.push_back(device);
  }
  return found;
}

class EglContext final : public OffscreenContext {
public:
  // A 4.5 core context on an initialised `display`, current with no surface
  // where the display allows it (else a 1x1 pbuffer: the FBO is drawn into).
  static Result<std::unique_ptr<OffscreenContext>> create(EGLDisplay display, const std::string& where) {
    std::unique_ptr<EglContext> c(new EglContext());
    c->display_ = display; // from here the destructor releases it
    const char* extensions = egl->QueryString(display, EGL_EXTENSIONS);
    if (egl->BindAPI(EGL_OPENGL_API) == EGL_FALSE) {
      return fail("EGL " + where + ": no desktop OpenGL (eglBindAPI: " + errorName(egl->GetError()) + ")");
    }
    const bool configless = hasExtension(extensions, "EGL_KHR_no_config_context") ||
                            hasExtension(extensions, "EGL_MESA_configless_context");
    const bool surfaceless = hasExtension(extensions, "EGL_KHR_surfaceless_context");
    EGLConfig config = EGL_NO_CONFIG_KHR;
    if (!configless || !surfaceless) {
      const EGLint wanted[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
      EGLint configs = 0;
      if (egl->ChooseConfig(display, wanted, &config, 1, &configs) == EGL_FALSE || configs < 1) {
        return fail("EGL " + where + ": no configuration for an OpenGL pbuffer");
      }
    }
    const EGLint attribs[] = {
        EGL_CONTEXT_MAJOR_VERSION,           4,       EGL_CONTEXT_MINOR_VERSION, 5, EGL_CONTEXT_OPENGL_PROFILE_MASK,
        EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    c->context_ = egl->CreateContext(display, config, EGL_NO_CONTEXT, attribs);
    if (c->context_ == EGL_NO_CONTEXT) {
      return fail("EGL " + where + ": cannot create an OpenGL 4.5 core context (" + errorName(egl->GetError()) + ")");
    }
    if (!surfaceless) {
      const EGLint size[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
      c->surface_ = egl->CreatePbufferSurface(display, config, size);
      if (c->surface_ == EGL_NO_SURFACE) {
        return fail("EGL " + where + ": cannot create a pbuffer (" + errorName(egl->GetError()) + ")");
      }
    }
    if (egl->MakeCurrent(display, c->surface_, c->surface_, c->context_) == EGL_FALSE) {
      return fail("EGL " + where + ": cannot make the context current (" + errorName(egl->GetError()) + ")");
    }
    c->current_ = true;
    if (auto loaded = c->loadFunctions(lookup); !loaded) {
      return fail("EGL " + where + ": " + loaded.error());
    }
    c->info_.api = "egl";
    return std::unique_ptr<OffscreenContext>(std::move(c));
  }

  ~EglContext() override {
    if (current_) {
      egl->MakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    }
    if (surface_ != EGL_NO_SURFACE) {
      egl->DestroySurface(display_, surface_);
    }
    if (context_ != EGL_NO_CONTEXT) {
      egl->DestroyContext(display_, context_);
    }
    releaseDisplay(display_);
  }
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  ContextInfo& mutableInfo() { return info_; }

private:
  EglContext() = default;
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  EGLSurface surface_ = EGL_NO_SURFACE;
  bool current_ = false;
};

// An initialised display on `platform`, counted as used once more.
Result<EGLDisplay> openDisplay(EGLenum platform, void* native, const std::string& where) {
  EGLDisplay display = egl->GetPlatformDisplay(platform, native, nullptr);
  if (display == EGL_NO_DISPLAY) {
    return fail("EGL " + where + ": no display (" + errorName(egl->GetError()) + ")");
  }
  const std::lock_guard hold(displayLock);
  EGLint major = 0, minor = 0;
  if (displayUsers[display] == 0 && egl->Initialize(display, &major, &minor) == EGL_FALSE) {
    displayUsers.erase(display);
    return fail("EGL " + where + ": cannot initialise (" + errorName(egl->GetError()) + ")");
  }
  ++displayUsers[display];
  return display;
}

} // namespace

Result<std::unique_ptr<OffscreenContext>> createEglContext(int gpu, bool hardwareOnly) {
  auto loaded = loadEgl();
  if (!loaded) {
    return fail("EGL: " + loaded.error());
  }
  if (egl->GetPlatformDisplay == nullptr) {
    return fail("EGL: no platform displays (EGL_EXT_platform_base): no EGL driver is installed (libglvnd reads "
                "/usr/share/glvnd/egl_vendor.d; Debian: libegl-mesa0, or the GPU's driver)");
  }
  const char* client = egl->QueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  int software = 0;
  const auto devices =
      hasExtension(client, "EGL_EXT_platform_device") ? hardwareDevices(software) : std::vector<Device>{};
  if (!devices.empty()) {
    const int index = gpu % static_cast<int>(devices.size());
    const Device& device = devices[static_cast<std::size_t>(index)];
    const std::string where = "device " + std::to_string(index) + (device.name.empty() ? "" : " (" + device.name + ")");
    auto display = openDisplay(EGL_PLATFORM_DEVICE_EXT, device.handle, where);
    if (!display) {
      return fail(display.error());
    }
    auto context = EglContext::create(*display, where);
    if (!context) {
      return context;
    }
    ContextInfo& info = static_cast<EglContext&>(**context).mutableInfo();
    info.platform = "device";
    info.device = device.name;
    info.gpu = index;
    info.hardwareDevices = static_cast<int>(devices.size());
    if (gpu >= static_cast<int>(devices.size())) {
      info.note = "GPU " + std::to_string(gpu) + " is device " + std::to_string(index) + " of " +
                  std::to_string(devices.size()) + " (modulo their count)";
    }
    return context;
  }
  const std::string none =
      egl->QueryDevices == nullptr || !hasExtension(client, "EGL_EXT_platform_device")
          ? "no EGL device platform (EGL_EXT_device_enumeration, EGL_EXT_platform_device)"
          : "no EGL device with a hardware renderer (" + std::to_string(software) + " software device(s))";
  if (hardwareOnly) {
    return fail(none);
  }
  if (!hasExtension(client, "EGL_MESA_platform_surfaceless")) {
    return fail("EGL: " + none + ", and no Mesa surfaceless platform (EGL_MESA_platform_surfaceless)");
  }
  auto display = openDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, "surfaceless");
  if (!display) {
    return fail(display.error());
  }
  auto context = EglContext::create(*display, "surfaceless");
  if (!context) {
    return context;
  }
  ContextInfo& info = static_cast<EglContext&>(**context).mutableInfo();
  info.platform = "surfaceless";
  info.note = none + "; Mesa surfaceless platform";
  return context;
}

} // namespace terrain::gl
