// EGL without a display: libEGL loaded with dlopen (local until it is the
// backend), a context made current on a device, surfaceless or default
// display.
#include <dlfcn.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#if __has_include(<EGL/egl.h>) && __has_include(<EGL/eglext.h>)
#define ORTHOLAB_HAVE_EGL 1
#include <EGL/egl.h>
#include <EGL/eglext.h>
#else
#define ORTHOLAB_HAVE_EGL 0
#endif

#include "render/gl_context.h"

namespace ortholab {

#if ORTHOLAB_HAVE_EGL

namespace {

// libEGL's entry points, looked up once with dlopen/dlsym.
struct EglApi {
  void* lib = nullptr;
  std::string error;  // why it could not be loaded
  PFNEGLGETPROCADDRESSPROC GetProcAddress = nullptr;
  PFNEGLQUERYSTRINGPROC QueryString = nullptr;
  PFNEGLGETERRORPROC GetError = nullptr;
  PFNEGLGETDISPLAYPROC GetDisplay = nullptr;
  PFNEGLINITIALIZEPROC Initialize = nullptr;
  PFNEGLBINDAPIPROC BindAPI = nullptr;
  PFNEGLCHOOSECONFIGPROC ChooseConfig = nullptr;
  PFNEGLCREATECONTEXTPROC CreateContext = nullptr;
  PFNEGLCREATEPBUFFERSURFACEPROC CreatePbufferSurface = nullptr;
  PFNEGLMAKECURRENTPROC MakeCurrent = nullptr;
  PFNEGLDESTROYCONTEXTPROC DestroyContext = nullptr;
  PFNEGLDESTROYSURFACEPROC DestroySurface = nullptr;
  PFNEGLGETPLATFORMDISPLAYEXTPROC GetPlatformDisplayEXT = nullptr;
  PFNEGLQUERYDEVICESEXTPROC QueryDevicesEXT = nullptr;
};

const EglApi& Egl() {
  static EglApi api = [] {
    EglApi a;
    std::string why;
    const char* name = nullptr;
    a.lib = OpenLocal({"libEGL.so.1"}, &name, &why);
    if (!a.lib) {
      a.error = "cannot load libEGL.so.1 (" + why + ")";
      return a;
    }
    const bool ok =
        Bind(a.lib, a.GetProcAddress, "eglGetProcAddress") &
        Bind(a.lib, a.QueryString, "eglQueryString") &
        Bind(a.lib, a.GetError, "eglGetError") &
        Bind(a.lib, a.GetDisplay, "eglGetDisplay") &
        Bind(a.lib, a.Initialize, "eglInitialize") &
        Bind(a.lib, a.BindAPI, "eglBindAPI") &
        Bind(a.lib, a.ChooseConfig, "eglChooseConfig") &
        Bind(a.lib, a.CreateContext, "eglCreateContext") &
        Bind(a.lib, a.CreatePbufferSurface, "eglCreatePbufferSurface") &
        Bind(a.lib, a.MakeCurrent, "eglMakeCurrent") &
        Bind(a.lib, a.DestroyContext, "eglDestroyContext") &
        Bind(a.lib, a.DestroySurface, "eglDestroySurface");
    if (!ok) {
      a.error = "libEGL.so.1 lacks EGL 1.4 entry points";
      dlclose(a.lib);
      a.lib = nullptr;
      return a;
    }
    a.GetPlatformDisplayEXT = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        a.GetProcAddress("eglGetPlatformDisplayEXT"));
    a.QueryDevicesEXT = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(
        a.GetProcAddress("eglQueryDevicesEXT"));
    return a;
  }();
  return api;
}

std::string EglErrorName(EGLint code) {
  static const char* names[] = {
      "EGL_SUCCESS",       "EGL_NOT_INITIALIZED",     "EGL_BAD_ACCESS",
      "EGL_BAD_ALLOC",     "EGL_BAD_ATTRIBUTE",       "EGL_BAD_CONFIG",
      "EGL_BAD_CONTEXT",   "EGL_BAD_CURRENT_SURFACE", "EGL_BAD_DISPLAY",
      "EGL_BAD_MATCH",     "EGL_BAD_NATIVE_PIXMAP",   "EGL_BAD_NATIVE_WINDOW",
      "EGL_BAD_PARAMETER", "EGL_BAD_SURFACE",         "EGL_CONTEXT_LOST"};
  if (code >= EGL_SUCCESS && code <= EGL_CONTEXT_LOST) {
    return names[code - EGL_SUCCESS];
  }
  char buf[32];
  std::snprintf(buf, sizeof(buf), "EGL error 0x%x", code);
  return buf;
}

bool HasExtension(const char* list, const char* name) {
  if (!list) return false;
  const size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)); p += n) {
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) {
      return true;
    }
  }
  return false;
}

}  // namespace

std::string StartEgl(EglHandles* out) {
  const EglApi& egl = Egl();
  if (!egl.lib) return egl.error;
  const char* client = egl.QueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  std::vector<std::pair<std::string, EGLDisplay>> displays;
  if (egl.GetPlatformDisplayEXT && egl.QueryDevicesEXT &&
      HasExtension(client, "EGL_EXT_platform_device")) {
    EGLDeviceEXT devices[8];
    EGLint count = 0;
    if (egl.QueryDevicesEXT(8, devices, &count)) {
      for (EGLint i = 0; i < count; ++i) {
        displays.emplace_back("device " + std::to_string(i),
                              egl.GetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT,
                                                        devices[i], nullptr));
      }
    }
  }
  if (egl.GetPlatformDisplayEXT &&
      HasExtension(client, "EGL_MESA_platform_surfaceless")) {
    displays.emplace_back(
        "surfaceless", egl.GetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA,
                                                 EGL_DEFAULT_DISPLAY, nullptr));
  }
  displays.emplace_back("default", egl.GetDisplay(EGL_DEFAULT_DISPLAY));

  std::string failures;
  auto fail = [&](const std::string& name, const char* step) {
    failures += (failures.empty() ? "" : ", ") + name + ": " + step +
                " failed (" + EglErrorName(egl.GetError()) + ")";
  };
  for (const auto& [name, display] : displays) {
    EGLint major = 0, minor = 0;
    if (display == EGL_NO_DISPLAY) {
      fail(name, "eglGetDisplay");
      continue;
    }
    if (!egl.Initialize(display, &major, &minor)) {
      fail(name, "eglInitialize");
      continue;
    }
    // clang-format off
    const EGLint config_attribs[] = {
        EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
        EGL_RED_SIZE,     8,               EGL_GREEN_SIZE,      8,
        EGL_BLUE_SIZE,    8,               EGL_ALPHA_SIZE,      8,
        EGL_DEPTH_SIZE,   24,              EGL_STENCIL_SIZE,    8,
        EGL_NONE};
    // clang-format on
    EGLConfig config;
    EGLint configs = 0;
    if (!egl.ChooseConfig(display, config_attribs, &config, 1, &configs) ||
        configs < 1) {
      fail(name, "eglChooseConfig(RGBA8, depth 24, OpenGL, pbuffer)");
      continue;
    }
    if (!egl.BindAPI(EGL_OPENGL_API)) {
      fail(name, "eglBindAPI(EGL_OPENGL_API)");
      continue;
    }
    EGLContext context =
        egl.CreateContext(display, config, EGL_NO_CONTEXT, nullptr);
    if (context == EGL_NO_CONTEXT) {
      fail(name, "eglCreateContext");
      continue;
    }
    // MuJoCo draws into its own framebuffer object: no window surface needed.
    EGLSurface surface = EGL_NO_SURFACE;
    if (!HasExtension(egl.QueryString(display, EGL_EXTENSIONS),
                      "EGL_KHR_surfaceless_context")) {
      const EGLint pbuffer_attribs[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
      surface = egl.CreatePbufferSurface(display, config, pbuffer_attribs);
      if (surface == EGL_NO_SURFACE) {
        fail(name, "eglCreatePbufferSurface");
        egl.DestroyContext(display, context);
        continue;
      }
    }
    if (!egl.MakeCurrent(display, surface, surface, context)) {
      fail(name, "eglMakeCurrent");
      if (surface != EGL_NO_SURFACE) egl.DestroySurface(display, surface);
      egl.DestroyContext(display, context);
      continue;
    }
    out->display = display;
    out->context = context;
    out->surface = surface;
    return "";
  }
  return "no display could start (" + failures + ")";
}

void MakeEglCurrent(const EglHandles& h) {
  Egl().MakeCurrent(h.display, h.surface, h.surface, h.context);
}

void ReleaseEgl(EglHandles* h) {
  const EglApi& egl = Egl();
  egl.MakeCurrent(h->display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  if (h->surface) egl.DestroySurface(h->display, h->surface);
  egl.DestroyContext(h->display, h->context);
  h->context = h->surface = nullptr;
}

void PromoteEgl() {
  dlopen("libEGL.so.1", RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD);
}

#else  // !ORTHOLAB_HAVE_EGL

std::string StartEgl(EglHandles*) {
  return "ortholab was built without the EGL headers (install libegl-dev "
         "and rebuild)";
}
void MakeEglCurrent(const EglHandles&) {}
void ReleaseEgl(EglHandles*) {}
void PromoteEgl() {}

#endif  // ORTHOLAB_HAVE_EGL

}  // namespace ortholab
