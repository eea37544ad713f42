// OffscreenRenderer: a GL context of the first backend that starts, and
// MuJoCo's scene and render context drawing into it.
#include <algorithm>
#include <csetjmp>
#include <cstdio>
#include <string>
#include <vector>

#include "core/error.h"
#include "render/gl_context.h"
#include "render/render.h"

namespace ortholab {
namespace {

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

// MuJoCo's GL loader (mjGladLoadGL) runs once per process with the context
// current at the first mjr_makeContext, and binds to eglGetProcAddress when
// that symbol is global, else to OSMesaGetProcAddress (both libraries are
// loaded local; the backend's is made global first). The backend of the
// first renderer is recorded here; later renderers must use the same one.
GlBackend g_bound_backend = GlBackend::kAuto;  // kAuto: none yet

}  // namespace

int FindCamera(const mjModel* m, const std::string& name) {
  if (name.empty()) return -1;
  int id = mj_name2id(m, mjOBJ_CAMERA, name.c_str());
  if (id < 0) {
    throw InputError("--camera", "",
                     "no camera '" + name + "' (" + CameraList(m) + ")");
  }
  return id;
}

OffscreenRenderer::OffscreenRenderer(const mjModel* m, int width, int height,
                                     const std::string& camera, GlBackend gl)
    : width_(width), height_(height) {
  if (width < 1 || height < 1 || width > kMaxImageSize ||
      height > kMaxImageSize) {
    throw InputError("", "--width/--height",
                     "expected an image size in 1.." +
                         std::to_string(kMaxImageSize) + ", got " +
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
    if (backend_ == GlBackend::kEgl) {
      PromoteEgl();
    } else {
      PromoteOsmesa();
    }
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
    MakeOsmesaCurrent(static_cast<OSMesaContext>(osmesa_), &gl_buffer_, width_,
                      height_);
  } else if (egl_context_) {
    MakeEglCurrent({egl_display_, egl_context_, egl_surface_});
  }
}

void OffscreenRenderer::ReleaseGl() {
  if (osmesa_) {
    ReleaseOsmesa(static_cast<OSMesaContext>(osmesa_));
    osmesa_ = nullptr;
  }
  if (egl_context_) {
    EglHandles h{egl_display_, egl_context_, egl_surface_};
    ReleaseEgl(&h);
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

}  // namespace ortholab
