#include "render/render.h"

// EGL is loaded with dlopen (types and constants from the headers only), so
// the binary runs where libEGL is not installed; without the headers
// (libegl-dev) it is built without EGL, which then reports that it is
// unavailable.
#if __has_include(<EGL/egl.h>) && __has_include(<EGL/eglext.h>)
#define ORTHOLAB_HAVE_EGL 1
#include <EGL/egl.h>
#include <EGL/eglext.h>
#else
#define ORTHOLAB_HAVE_EGL 0
#endif
#include <GL/osmesa.h>
#include <dlfcn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <cmath>
#include <csetjmp>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <type_traits>

#include "controllers/registry.h"
#include "core/error.h"
#include "core/files.h"
#include "core/text.h"
#include "experiment/observation.h"
#include "experiment/signal.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

constexpr int kMaxSize = 8192;

// MuJoCo reports renderer failures through mju_error, whose default handler
// exits the process. While a renderer is being made, errors jump back here
// instead (single-threaded: the CLI and tests make renderers on one thread).
std::jmp_buf* g_error_jump = nullptr;
char g_error_message[1024];

void JumpOnError(const char* msg) {
  std::snprintf(g_error_message, sizeof(g_error_message), "%s", msg);
  std::longjmp(*g_error_jump, 1);
}

std::string CameraList(const mjModel* m) {
  std::string s;
  for (int i = 0; i < m->ncam; ++i) {
    s += (s.empty() ? "" : ", ") + ObjectName(m, mjOBJ_CAMERA, i);
  }
  return s.empty() ? "the model has none" : "cameras: " + s;
}

class VideoSink : public FrameSink {
 public:
  VideoSink(const std::string& out_path, int width, int height, double fps)
      : out_path_(out_path) {
    if (!ProgramOnPath("ffmpeg")) {
      throw std::runtime_error(
          "ffmpeg not found on PATH (needed to write " + out_path +
          "; install ffmpeg or use --frames DIR for PNG frames)");
    }
    char size[64], rate[64];
    std::snprintf(size, sizeof(size), "%dx%d", width, height);
    std::snprintf(rate, sizeof(rate), "%.9g", fps);
    const std::string command =
        std::string(
            "ffmpeg -y -loglevel error -f rawvideo -pix_fmt rgb24 -s ") +
        size + " -r " + rate + " -i - -pix_fmt yuv420p -vcodec libx264 " +
        ShellQuote(out_path);
    // A dead ffmpeg must fail the write, not kill the process with SIGPIPE.
    old_sigpipe_ = std::signal(SIGPIPE, SIG_IGN);
    pipe_ = ::popen(command.c_str(), "w");
    if (!pipe_) {
      std::signal(SIGPIPE, old_sigpipe_);
      throw std::runtime_error("cannot start ffmpeg: " + command);
    }
  }
  ~VideoSink() override {
    if (pipe_) ::pclose(pipe_);
    if (!restored_) std::signal(SIGPIPE, old_sigpipe_);
  }
  void Write(const std::vector<unsigned char>& rgb) override {
    if (std::fwrite(rgb.data(), 1, rgb.size(), pipe_) != rgb.size()) {
      Close();
      throw std::runtime_error("ffmpeg stopped reading frames (writing " +
                               out_path_ + ")");
    }
  }
  void Close() override {
    if (!pipe_) return;
    int status = ::pclose(pipe_);
    pipe_ = nullptr;
    std::signal(SIGPIPE, old_sigpipe_);
    restored_ = true;
    if (status != 0) {
      throw std::runtime_error("ffmpeg failed writing " + out_path_ +
                               " (status " + std::to_string(status) + ")");
    }
  }

 private:
  std::string out_path_;
  FILE* pipe_ = nullptr;
  void (*old_sigpipe_)(int) = SIG_DFL;
  bool restored_ = false;
};

void AppendBigEndian32(std::vector<unsigned char>* out, uint32_t v) {
  out->push_back(static_cast<unsigned char>(v >> 24));
  out->push_back(static_cast<unsigned char>(v >> 16));
  out->push_back(static_cast<unsigned char>(v >> 8));
  out->push_back(static_cast<unsigned char>(v));
}

// Appends one PNG chunk: big-endian length, type, data, CRC-32 of type+data.
void AppendChunk(std::vector<unsigned char>* out, const char type[4],
                 const unsigned char* data, size_t size) {
  AppendBigEndian32(out, static_cast<uint32_t>(size));
  const size_t type_at = out->size();
  out->insert(out->end(), type, type + 4);
  out->insert(out->end(), data, data + size);
  const uLong crc = crc32(crc32(0L, Z_NULL, 0), out->data() + type_at,
                          static_cast<uInt>(size + 4));
  AppendBigEndian32(out, static_cast<uint32_t>(crc));
}

// An 8-bit RGB PNG (colour type 2) of `rgb` (width*height*3 bytes, rows top
// to bottom): every row filtered with Sub (filter type 1), one IDAT chunk
// compressed by zlib at level 6.
std::vector<unsigned char> EncodePng(const std::vector<unsigned char>& rgb,
                                     int width, int height) {
  const size_t stride = static_cast<size_t>(width) * 3;
  std::vector<unsigned char> filtered((stride + 1) * height);
  for (int y = 0; y < height; ++y) {
    const unsigned char* row = rgb.data() + y * stride;
    unsigned char* dst = filtered.data() + y * (stride + 1);
    dst[0] = 1;  // Sub: each byte minus the same channel of the left pixel
    for (size_t i = 0; i < stride; ++i) {
      dst[1 + i] =
          static_cast<unsigned char>(row[i] - (i >= 3 ? row[i - 3] : 0));
    }
  }
  uLongf packed_size = compressBound(static_cast<uLong>(filtered.size()));
  std::vector<unsigned char> packed(packed_size);
  if (compress2(packed.data(), &packed_size, filtered.data(),
                static_cast<uLong>(filtered.size()), 6) != Z_OK) {
    throw std::runtime_error("zlib could not compress a frame");
  }
  std::vector<unsigned char> png = {0x89, 'P',  'N',  'G',
                                    '\r', '\n', 0x1a, '\n'};
  std::vector<unsigned char> ihdr;
  AppendBigEndian32(&ihdr, static_cast<uint32_t>(width));
  AppendBigEndian32(&ihdr, static_cast<uint32_t>(height));
  // bit depth 8, colour type 2 (RGB), deflate, adaptive filtering, no
  // interlace
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});
  AppendChunk(&png, "IHDR", ihdr.data(), ihdr.size());
  AppendChunk(&png, "IDAT", packed.data(), packed_size);
  AppendChunk(&png, "IEND", nullptr, 0);
  return png;
}

class PngSink : public FrameSink {
 public:
  PngSink(const std::string& dir, int width, int height)
      : dir_(dir), width_(width), height_(height) {
    if (width < 1 || height < 1 || width > kMaxSize || height > kMaxSize) {
      throw InputError("", "--width/--height",
                       "expected a size within 1..8192, got " +
                           std::to_string(width) + "x" +
                           std::to_string(height));
    }
    std::error_code ec;
    fs::create_directories(dir_, ec);
    if (ec || !fs::is_directory(dir_)) {
      throw std::runtime_error("cannot create frames folder " + dir_ + ": " +
                               ec.message());
    }
    RemoveOrphanTemporaries(dir_);
  }
  void Write(const std::vector<unsigned char>& rgb) override {
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%05ld.png", count_);
    const std::string path = (fs::path(dir_) / name).string();
    if (rgb.size() != static_cast<size_t>(width_) * height_ * 3) {
      throw std::runtime_error(
          "cannot write " + path + ": got " + std::to_string(rgb.size()) +
          " bytes for a frame of " + std::to_string(width_) + "x" +
          std::to_string(height_) + " RGB");
    }
    const std::vector<unsigned char> png = EncodePng(rgb, width_, height_);
    // Atomic (a killed render never leaves a partial frame_NNNNN.png) and
    // through an exclusive temporary, as every file ortholab writes.
    WriteFileAtomic(path, std::string(png.begin(), png.end()));
    ++count_;
  }
  void Close() override {}

 private:
  std::string dir_;
  int width_, height_;
  long count_ = 0;
};

std::string FormatValue(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.4g", v);
  return buf;
}

// ------------------------------------------------------------ GL backends

// MuJoCo's GL loader (mjGladLoadGL) runs once per process with the context
// current at the first mjr_makeContext, and binds to eglGetProcAddress when
// that symbol is global, else to OSMesaGetProcAddress. The backend of the
// first renderer is recorded here; later renderers must use the same one.
GlBackend g_bound_backend = GlBackend::kAuto;  // kAuto: none yet

const char* DisplayName(GlBackend b) {
  return b == GlBackend::kEgl ? "EGL" : "OSMesa";
}

// Starts an OSMesa context, current on a small buffer; "" or what failed.
// The context is returned through `out` (nullptr when failing).
std::string StartOsmesa(int width, int height, std::vector<unsigned char>* buf,
                        OSMesaContext* out) {
  *out = nullptr;
  OSMesaContext ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (!ctx) return "OSMesaCreateContextExt failed";
  buf->assign(static_cast<size_t>(width) * height * 4, 0);
  if (!OSMesaMakeCurrent(ctx, buf->data(), GL_UNSIGNED_BYTE, width, height)) {
    OSMesaDestroyContext(ctx);
    return "OSMesaMakeCurrent failed";
  }
  *out = ctx;
  return "";
}

#if ORTHOLAB_HAVE_EGL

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
    // Local first: MuJoCo must not see eglGetProcAddress unless EGL is the
    // backend (see g_bound_backend); PromoteEgl makes it global.
    a.lib = dlopen("libEGL.so.1", RTLD_NOW | RTLD_LOCAL);
    if (!a.lib) {
      const char* e = dlerror();
      a.error = std::string("cannot load libEGL.so.1 (") +
                (e ? e : "not found") + ")";
      return a;
    }
    bool ok = true;
    auto get = [&](auto& fn, const char* name) {
      fn = reinterpret_cast<std::remove_reference_t<decltype(fn)>>(
          dlsym(a.lib, name));
      if (!fn) ok = false;
    };
    get(a.GetProcAddress, "eglGetProcAddress");
    get(a.QueryString, "eglQueryString");
    get(a.GetError, "eglGetError");
    get(a.GetDisplay, "eglGetDisplay");
    get(a.Initialize, "eglInitialize");
    get(a.BindAPI, "eglBindAPI");
    get(a.ChooseConfig, "eglChooseConfig");
    get(a.CreateContext, "eglCreateContext");
    get(a.CreatePbufferSurface, "eglCreatePbufferSurface");
    get(a.MakeCurrent, "eglMakeCurrent");
    get(a.DestroyContext, "eglDestroyContext");
    get(a.DestroySurface, "eglDestroySurface");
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

struct EglHandles {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  EGLSurface surface = EGL_NO_SURFACE;
};

// Makes a desktop OpenGL context current without a window system: on the
// first EGL device (EGL_EXT_platform_device, e.g. a headless GPU), else
// Mesa's surfaceless platform, else the default display. "" or what failed.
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

// Makes eglGetProcAddress global, so that MuJoCo's GL loader uses it.
void PromoteEgl() {
  dlopen("libEGL.so.1", RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD);
}

#else  // !ORTHOLAB_HAVE_EGL

struct EglHandles {
  void* display = nullptr;
  void* context = nullptr;
  void* surface = nullptr;
};
std::string StartEgl(EglHandles*) {
  return "ortholab was built without the EGL headers (install libegl-dev "
         "and rebuild)";
}
void PromoteEgl() {}

#endif  // ORTHOLAB_HAVE_EGL

// Starts `backend` once in a forked child and reports how that went: "" when
// it worked, else what failed. A GL stack can crash while starting (Mesa's
// OSMesa dereferences a null screen when GALLIUM_DRIVER names no driver);
// probing in a child turns that into an error instead of killing ortholab.
// The result is kept for the process. When no child can be made, "" (the
// parent then tries directly).
std::string Probe(GlBackend backend) {
  static std::string results[2];
  static bool probed[2] = {false, false};
  const int slot = backend == GlBackend::kEgl ? 1 : 0;
  if (probed[slot]) return results[slot];
  int fds[2];
  if (::pipe(fds) != 0) return "";
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    return "";
  }
  if (pid == 0) {
    ::close(fds[0]);
    std::string why;
    if (backend == GlBackend::kEgl) {
      EglHandles h;
      why = StartEgl(&h);
    } else {
      std::vector<unsigned char> buf;
      OSMesaContext ctx;
      why = StartOsmesa(16, 16, &buf, &ctx);
    }
    if (why.empty()) {
      why = "ok";
    } else {
      why = "!" + why;
    }
    ssize_t ignored = ::write(fds[1], why.data(), why.size());
    (void)ignored;
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string text;
  char buf[512];
  for (;;) {
    const ssize_t n = ::read(fds[0], buf, sizeof(buf));
    if (n > 0) {
      text.append(buf, static_cast<size_t>(n));
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      break;
    }
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  std::string result;
  if (WIFSIGNALED(status)) {
    const char* sig = strsignal(WTERMSIG(status));
    result = std::string("crashed while starting (signal ") +
             std::to_string(WTERMSIG(status)) + ", " + (sig ? sig : "?") +
             "; seen in a probe process)";
  } else if (text == "ok") {
    result = "";
  } else if (!text.empty() && text[0] == '!') {
    result = text.substr(1);
  } else {
    result = "the probe process ended without a report (status " +
             std::to_string(status) + ")";
  }
  probed[slot] = true;
  results[slot] = result;
  return result;
}

}  // namespace

GlBackend ParseGlBackend(const std::string& text) {
  if (text == "auto") return GlBackend::kAuto;
  if (text == "osmesa") return GlBackend::kOsmesa;
  if (text == "egl") return GlBackend::kEgl;
  throw InputError("", "ORTHOLAB_GL",
                   "expected auto, osmesa or egl, got '" + text + "'");
}

GlBackend GlBackendFromEnvironment() {
  const char* env = std::getenv("ORTHOLAB_GL");
  if (!env || !*env) return GlBackend::kAuto;
  return ParseGlBackend(env);
}

std::string GlBackendName(GlBackend backend) {
  switch (backend) {
    case GlBackend::kFromEnvironment:
      return "from-environment";
    case GlBackend::kAuto:
      return "auto";
    case GlBackend::kOsmesa:
      return "osmesa";
    case GlBackend::kEgl:
      return "egl";
  }
  return "?";
}

NoGlBackendError::NoGlBackendError(const std::string& detail)
    : std::runtime_error("no GL backend: " + detail) {}

int FindCamera(const mjModel* m, const std::string& name) {
  if (name.empty()) return -1;
  int id = mj_name2id(m, mjOBJ_CAMERA, name.c_str());
  if (id < 0) {
    throw InputError("", "--camera",
                     "no camera '" + name + "' (" + CameraList(m) + ")");
  }
  return id;
}

OffscreenRenderer::OffscreenRenderer(const mjModel* m, int width, int height,
                                     const std::string& camera, GlBackend gl)
    : width_(width), height_(height) {
  if (width < 1 || height < 1 || width > kMaxSize || height > kMaxSize) {
    throw InputError("", "--width/--height",
                     "expected an image size in 1.." +
                         std::to_string(kMaxSize) + ", got " +
                         std::to_string(width) + "x" + std::to_string(height));
  }
  const int camera_id = FindCamera(m, camera);
  const GlBackend requested =
      gl == GlBackend::kFromEnvironment ? GlBackendFromEnvironment() : gl;
  mjv_defaultCamera(&camera_);
  if (camera_id >= 0) {
    camera_.type = mjCAMERA_FIXED;
    camera_.fixedcamid = camera_id;
  } else {
    camera_.type = mjCAMERA_FREE;
    for (int i = 0; i < 3; ++i) camera_.lookat[i] = m->stat.center[i];
    camera_.distance = 1.5 * m->stat.extent;
    camera_.azimuth = m->vis.global.azimuth;
    camera_.elevation = m->vis.global.elevation;
  }
  mjv_defaultOption(&option_);
  mjv_defaultScene(&scene_);
  mjr_defaultContext(&context_);

  // The backends to try, in order.
  std::vector<GlBackend> order;
  if (requested == GlBackend::kAuto) {
    if (g_bound_backend != GlBackend::kAuto) {
      order = {g_bound_backend};
    } else {
      order = {GlBackend::kOsmesa, GlBackend::kEgl};
    }
  } else {
    if (g_bound_backend != GlBackend::kAuto && requested != g_bound_backend) {
      throw NoGlBackendError(
          std::string(DisplayName(requested)) + " was asked for, but " +
          "MuJoCo's GL loader in this process is already bound to " +
          DisplayName(g_bound_backend) +
          " (it loads GL functions once per process)");
    }
    order = {requested};
  }
  std::string failures;
  for (GlBackend b : order) {
    std::string why = Probe(b);
    if (why.empty()) {
      if (b == GlBackend::kEgl) {
        EglHandles h;
        why = StartEgl(&h);
        egl_display_ = h.display;
        egl_context_ = h.context;
        egl_surface_ = h.surface;
      } else {
        OSMesaContext ctx;
        why = StartOsmesa(width, height, &gl_buffer_, &ctx);
        osmesa_ = ctx;
      }
    }
    if (why.empty()) {
      backend_ = b;
      break;
    }
    failures +=
        std::string(failures.empty() ? "" : "; ") + DisplayName(b) + ": " + why;
  }
  if (backend_ == GlBackend::kAuto) {
    throw NoGlBackendError(failures +
                           " (ORTHOLAB_GL=" + GlBackendName(requested) + ")");
  }

  // Our own copy, with an offscreen buffer at least as large as the image.
  model_.reset(mj_copyModel(nullptr, m));
  if (!model_) {
    ReleaseGl();
    throw std::runtime_error("cannot copy the model for rendering");
  }
  model_->vis.global.offwidth = std::max(model_->vis.global.offwidth, width);
  model_->vis.global.offheight = std::max(model_->vis.global.offheight, height);

  // MuJoCo's GL loader binds to this backend on the first mjr_makeContext.
  if (g_bound_backend == GlBackend::kAuto) {
    if (backend_ == GlBackend::kEgl) PromoteEgl();
    g_bound_backend = backend_;
  }
  std::jmp_buf jump;
  void (*old_error)(const char*) = mju_user_error;
  g_error_jump = &jump;
  if (setjmp(jump) != 0) {
    mju_user_error = old_error;
    g_error_jump = nullptr;
    // The half-made GL context is abandoned (freeing it could fail the same
    // way); the scene needs no GL.
    if (scene_made_) mjv_freeScene(&scene_);
    scene_made_ = false;
    context_made_ = false;
    ReleaseGl();
    throw NoGlBackendError(std::string(DisplayName(backend_)) +
                           ": MuJoCo's renderer could not start (" +
                           g_error_message + ")");
  }
  mju_user_error = JumpOnError;
  mjv_makeScene(model_.get(), &scene_, 2000);
  scene_made_ = true;
  mjr_makeContext(model_.get(), &context_, mjFONTSCALE_150);
  context_made_ = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &context_);
  if (context_.currentBuffer != mjFB_OFFSCREEN) {
    JumpOnError("the offscreen framebuffer is not available");
  }
  mju_user_error = old_error;
  g_error_jump = nullptr;

  raw_.resize(static_cast<size_t>(width) * height * 3);
  rgb_.resize(raw_.size());
}

void OffscreenRenderer::MakeCurrent() {
  if (osmesa_) {
    OSMesaMakeCurrent(static_cast<OSMesaContext>(osmesa_), gl_buffer_.data(),
                      GL_UNSIGNED_BYTE, width_, height_);
  } else if (egl_context_) {
#if ORTHOLAB_HAVE_EGL
    Egl().MakeCurrent(egl_display_, egl_surface_, egl_surface_, egl_context_);
#endif
  }
}

void OffscreenRenderer::ReleaseGl() {
  if (osmesa_) {
    OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
    OSMesaDestroyContext(static_cast<OSMesaContext>(osmesa_));
    osmesa_ = nullptr;
  }
  if (egl_context_) {
#if ORTHOLAB_HAVE_EGL
    const EglApi& egl = Egl();
    // The display stays initialised: other renderers may share it.
    egl.MakeCurrent(egl_display_, EGL_NO_SURFACE, EGL_NO_SURFACE,
                    EGL_NO_CONTEXT);
    if (egl_surface_) egl.DestroySurface(egl_display_, egl_surface_);
    egl.DestroyContext(egl_display_, egl_context_);
#endif
    egl_context_ = egl_surface_ = nullptr;
  }
}

OffscreenRenderer::~OffscreenRenderer() {
  if (osmesa_ || egl_context_) {
    MakeCurrent();
    if (context_made_) mjr_freeContext(&context_);
    if (scene_made_) mjv_freeScene(&scene_);
    ReleaseGl();
  }
}

const std::vector<unsigned char>& OffscreenRenderer::Render(
    mjData* d, const std::string& overlay_left,
    const std::string& overlay_right) {
  MakeCurrent();
  mjr_setBuffer(mjFB_OFFSCREEN, &context_);
  mjrRect viewport = {0, 0, width_, height_};
  mjv_updateScene(model_.get(), d, &option_, nullptr, &camera_, mjCAT_ALL,
                  &scene_);
  mjr_render(viewport, &scene_, &context_);
  if (!overlay_left.empty() || !overlay_right.empty()) {
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport, overlay_left.c_str(),
                overlay_right.c_str(), &context_);
  }
  mjr_readPixels(raw_.data(), nullptr, viewport, &context_);
  // OpenGL rows are bottom-up.
  const size_t row = static_cast<size_t>(width_) * 3;
  for (int y = 0; y < height_; ++y) {
    std::copy(raw_.begin() + (height_ - 1 - y) * row,
              raw_.begin() + (height_ - y) * row, rgb_.begin() + y * row);
  }
  return rgb_;
}

std::unique_ptr<FrameSink> MakeVideoSink(const std::string& out_path, int width,
                                         int height, double fps) {
  if (width % 2 != 0 || height % 2 != 0) {
    throw InputError("", "--width/--height",
                     "a video needs an even width and height, got " +
                         std::to_string(width) + "x" + std::to_string(height) +
                         " (or use --frames DIR)");
  }
  return std::make_unique<VideoSink>(out_path, width, height, fps);
}

std::unique_ptr<FrameSink> MakePngSink(const std::string& dir, int width,
                                       int height) {
  return std::make_unique<PngSink>(dir, width, height);
}

RenderResult RenderExperiment(const ExperimentSpec& spec, const mjModel* base,
                              const RenderOptions& o) {
  if (!(o.fps > 0.0) || !std::isfinite(o.fps)) {
    throw InputError(
        "", "--fps",
        "expected a positive frame rate, got " + std::to_string(o.fps));
  }
  if (o.out.empty() && o.frames_dir.empty()) {
    throw InputError("", "--out", "expected an output video or --frames DIR");
  }
  const double dt_s = spec.timestep_s ? *spec.timestep_s : base->opt.timestep;
  const long frame_every = std::max(1L, std::lround(1.0 / (o.fps * dt_s)));
  const MetricsWindow& primary = spec.metrics.primary;

  // The renderer is made before the run, so a bad camera or size fails
  // before anything is simulated; the output is opened at the first frame,
  // after the run loop has checked the spec, so bad input leaves no file.
  // The run itself is the run loop's; frames come from its per-step hook.
  OffscreenRenderer renderer(base, o.width, o.height, o.camera, o.gl);
  if (o.frames_dir.empty() && (o.width % 2 != 0 || o.height % 2 != 0)) {
    MakeVideoSink("", o.width, o.height, 1.0);  // throws the size error
  }
  std::unique_ptr<FrameSink> sink;
  const std::string labels =
      "t (s)\n" + primary.signal + "\n" +
      (primary.reference_value ? std::string("reference") : primary.reference);

  RenderResult result;
  result.frame_fps = 1.0 / (frame_every * dt_s);
  int signal_index = -1, reference_index = -1;
  auto index_of = [](const std::vector<std::string>& columns,
                     const std::string& name) {
    for (size_t i = 0; i < columns.size(); ++i) {
      if (columns[i] == name) return static_cast<int>(i);
    }
    return -1;
  };
  auto draw = [&](const mjModel*, mjData* d, long step,
                  const std::vector<std::string>& columns, const double* row,
                  bool failed) {
    if (step % frame_every != 0 && !failed) return;
    if (!sink) {
      sink = o.frames_dir.empty()
                 ? MakeVideoSink(o.out, o.width, o.height,
                                 1.0 / (frame_every * dt_s))
                 : MakePngSink(o.frames_dir, o.width, o.height);
    }
    if (signal_index < 0) {
      // The run checked before its first step that these columns exist.
      signal_index = index_of(columns, primary.signal);
      if (!primary.reference_value)
        reference_index = index_of(columns, primary.reference);
    }
    const double reference = primary.reference_value ? *primary.reference_value
                                                     : row[reference_index];
    const std::string values = FormatValue(row[0]) + "\n" +
                               FormatValue(row[signal_index]) + "\n" +
                               FormatValue(reference);
    sink->Write(renderer.Render(d, labels, values));
    ++result.frames;
  };
  RunOutput out = RunExperiment(spec, base, draw);
  if (sink) sink->Close();
  result.status = out.status;
  result.message = out.message;
  result.steps = out.steps;
  return result;
}

}  // namespace ortholab
