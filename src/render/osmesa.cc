// OSMesa loaded with dlopen (local until it is the backend), so a process
// that never renders does not map it and the LLVM it pulls in.
#include <dlfcn.h>

#include <string>
#include <vector>

#include "render/gl_context.h"

namespace ortholab {
namespace {

// libOSMesa's entry points, looked up once with dlopen/dlsym.
struct OsmesaApi {
  void* lib = nullptr;
  const char* name = nullptr;  // the file name that loaded
  std::string error;           // why it could not be loaded
  decltype(&::OSMesaCreateContextExt) CreateContextExt = nullptr;
  decltype(&::OSMesaMakeCurrent) MakeCurrent = nullptr;
  decltype(&::OSMesaDestroyContext) DestroyContext = nullptr;
};

const OsmesaApi& Osmesa() {
  static OsmesaApi api = [] {
    OsmesaApi a;
    std::string failures;
    // Debian's libosmesa6 ships the versioned name; the plain one is the
    // development symlink.
    a.lib = OpenLocal({"libOSMesa.so.8", "libOSMesa.so"}, &a.name, &failures);
    if (!a.lib) {
      a.error = "cannot load libOSMesa (" + failures + "; install libosmesa6)";
      return a;
    }
    const bool ok = Bind(a.lib, a.CreateContextExt, "OSMesaCreateContextExt") &
                    Bind(a.lib, a.MakeCurrent, "OSMesaMakeCurrent") &
                    Bind(a.lib, a.DestroyContext, "OSMesaDestroyContext");
    if (!ok) {
      a.error = std::string(a.name) + " lacks the OSMesa entry points";
      dlclose(a.lib);
      a.lib = nullptr;
    }
    return a;
  }();
  return api;
}

}  // namespace

std::string StartOsmesa(int width, int height, std::vector<unsigned char>* buf,
                        OSMesaContext* out) {
  *out = nullptr;
  const OsmesaApi& osmesa = Osmesa();
  if (!osmesa.lib) return osmesa.error;
  OSMesaContext ctx = osmesa.CreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (!ctx) return "OSMesaCreateContextExt failed";
  buf->assign(static_cast<size_t>(width) * height * 4, 0);
  if (!osmesa.MakeCurrent(ctx, buf->data(), GL_UNSIGNED_BYTE, width, height)) {
    osmesa.DestroyContext(ctx);
    return "OSMesaMakeCurrent failed";
  }
  *out = ctx;
  return "";
}

void MakeOsmesaCurrent(OSMesaContext ctx, std::vector<unsigned char>* buf,
                       int width, int height) {
  Osmesa().MakeCurrent(ctx, buf->data(), GL_UNSIGNED_BYTE, width, height);
}

void ReleaseOsmesa(OSMesaContext ctx) {
  const OsmesaApi& osmesa = Osmesa();
  osmesa.MakeCurrent(nullptr, nullptr, 0, 0, 0);
  osmesa.DestroyContext(ctx);
}

void PromoteOsmesa() {
  const OsmesaApi& osmesa = Osmesa();
  if (osmesa.lib) dlopen(osmesa.name, RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD);
}

}  // namespace ortholab
