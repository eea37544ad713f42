// The GL contexts a renderer draws into, inside the render folder only:
// OSMesa and EGL without a display (both dlopen'ed when first used, so a
// process that does not render maps neither) and the probe that starts a
// backend once in a child process first.
#pragma once

#include <GL/osmesa.h>
#include <dlfcn.h>

#include <initializer_list>
#include <string>
#include <vector>

#include "render/render.h"

namespace ortholab {

// dlopen(RTLD_NOW | RTLD_LOCAL) of the first of `names` that loads, its
// name in *loaded; nullptr when none does, *why listing each failure. Local:
// MuJoCo's GL loader must not see a backend's GetProcAddress unless it is
// the backend (PromoteOsmesa, PromoteEgl make it global).
inline void* OpenLocal(std::initializer_list<const char*> names,
                       const char** loaded, std::string* why) {
  for (const char* name : names) {
    if (void* lib = dlopen(name, RTLD_NOW | RTLD_LOCAL)) {
      *loaded = name;
      return lib;
    }
    const char* e = dlerror();
    *why += std::string(why->empty() ? "" : "; ") +
            (e ? e : std::string(name) + ": not found");
  }
  return nullptr;
}

// Sets `fn` to the entry point `symbol` of `lib`, as fn's type; false when
// the library has none.
template <typename Fn>
bool Bind(void* lib, Fn& fn, const char* symbol) {
  fn = reinterpret_cast<Fn>(dlsym(lib, symbol));
  return fn != nullptr;
}

// "EGL" or "OSMesa", as messages name a backend.
const char* DisplayName(GlBackend b);

// Starts an OSMesa context, current on a width*height RGBA buffer `buf`;
// "" or what failed (also when libOSMesa cannot be loaded). The context is
// returned through `out` (nullptr when failing).
std::string StartOsmesa(int width, int height, std::vector<unsigned char>* buf,
                        OSMesaContext* out);
// Makes `ctx` current again on `buf` (width*height RGBA).
void MakeOsmesaCurrent(OSMesaContext ctx, std::vector<unsigned char>* buf,
                       int width, int height);
// Releases and destroys `ctx`.
void ReleaseOsmesa(OSMesaContext ctx);
// Makes libOSMesa global, so that MuJoCo's GL loader finds
// OSMesaGetProcAddress.
void PromoteOsmesa();

// An EGL context and its surface (EGL_NO_SURFACE when surfaceless); null
// handles when none.
struct EglHandles {
  void* display = nullptr;  // EGLDisplay
  void* context = nullptr;  // EGLContext
  void* surface = nullptr;  // EGLSurface
};

// Makes a desktop OpenGL context current without a window system: on the
// first EGL device (EGL_EXT_platform_device, e.g. a headless GPU), else
// Mesa's surfaceless platform, else the default display. "" or what failed
// (also when ortholab was built without the EGL headers).
std::string StartEgl(EglHandles* out);
// Makes `h` current again.
void MakeEglCurrent(const EglHandles& h);
// Releases `h`'s context and surface (the display stays initialised: other
// renderers may share it) and clears them.
void ReleaseEgl(EglHandles* h);
// Makes eglGetProcAddress global, so that MuJoCo's GL loader uses it.
void PromoteEgl();

// Starts `backend` once in a forked child and reports how that went: "" when
// it worked, else what failed. A GL stack can crash while starting (Mesa's
// OSMesa dereferences a null screen when GALLIUM_DRIVER names no driver);
// probing in a child turns that into an error instead of killing ortholab.
// The result is kept for the process. When no child can be made, "" (the
// parent then tries directly).
std::string Probe(GlBackend backend);

}  // namespace ortholab
