// Headless rendering of a run: an OpenGL context (OSMesa, or EGL without a
// display) that MuJoCo's renderer draws into, an overlay with the time and
// the primary metric's signal and reference, and frame sinks (ffmpeg video or
// PNG files). docs/render.md describes the command built on it.
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "experiment/runner.h"
#include "experiment/spec.h"

namespace ortholab {

// The largest image width or height a renderer or a PNG sink takes.
inline constexpr int kMaxImageSize = 8192;

// No OpenGL context could be made (every backend tried was missing, failed
// or crashed, or MuJoCo's renderer could not load GL through it). what()
// starts "no GL backend: " and names each backend tried with its failure.
class NoGlBackendError : public std::runtime_error {
 public:
  explicit NoGlBackendError(const std::string& detail);
};

// Which GL backend a renderer uses. kFromEnvironment reads ORTHOLAB_GL
// ("auto", "osmesa" or "egl"; unset or empty = auto). kAuto tries OSMesa,
// then EGL. MuJoCo loads its GL functions once per process, so all renderers
// of a process share the backend of the first one.
enum class GlBackend { kFromEnvironment, kAuto, kOsmesa, kEgl };

// "auto", "osmesa" or "egl"; throws InputError(path "ORTHOLAB_GL") for any
// other text (listing the choices).
GlBackend ParseGlBackend(const std::string& text);
// ParseGlBackend of $ORTHOLAB_GL, kAuto when unset or empty.
GlBackend GlBackendFromEnvironment();
// "from-environment", "auto", "osmesa", "egl".
std::string GlBackendName(GlBackend backend);

// Id of the camera called `name`, or -1 for "" (the free camera). Throws
// InputError("--camera", "", ...) listing the model's cameras for any other
// name.
int FindCamera(const mjModel* m, const std::string& name);

// Renders a model's state into an RGB image. Owns a GL context (OSMesa or
// EGL), a MuJoCo scene and a MuJoCo render context made from its own copy of
// the model (the offscreen buffer is enlarged to the image size when needed).
// Not thread-safe: one renderer per thread, the context is made current on
// every Render.
class OffscreenRenderer {
 public:
  // `camera` as FindCamera takes it. Throws InputError for a bad camera, a
  // size outside 1..8192 or a bad ORTHOLAB_GL, NoGlBackendError when no
  // context can be made. Each backend is first started once per process in a
  // child process, so a backend that crashes while starting is an error.
  OffscreenRenderer(const mjModel* m, int width, int height,
                    const std::string& camera = "",
                    GlBackend gl = GlBackend::kFromEnvironment);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  // Draws `d` (of a model with the same structure as the constructor's) and
  // returns width*height*3 bytes of RGB, rows top to bottom. `overlay_left`
  // and `overlay_right` are the two text columns drawn in the top-left
  // corner ("" for none; lines separated by '\n').
  const std::vector<unsigned char>& Render(
      mjData* d, const std::string& overlay_left = "",
      const std::string& overlay_right = "");

  int width() const { return width_; }
  int height() const { return height_; }
  // The backend in use: kOsmesa or kEgl.
  GlBackend backend() const { return backend_; }

 private:
  void MakeCurrent();
  void ReleaseGl();

  int width_, height_;
  GlBackend backend_ = GlBackend::kAuto;
  void* osmesa_ = nullptr;                // OSMesaContext
  void* egl_display_ = nullptr;           // EGLDisplay
  void* egl_context_ = nullptr;           // EGLContext
  void* egl_surface_ = nullptr;           // EGLSurface (a pbuffer) or none
  std::vector<unsigned char> gl_buffer_;  // OSMesa's RGBA window buffer
  ModelPtr model_;
  mjvScene scene_;
  mjrContext context_;
  mjvCamera camera_;
  mjvOption option_;
  std::vector<unsigned char> raw_, rgb_;
  bool scene_made_ = false, context_made_ = false;
};

// Where frames go.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  // `rgb`: width*height*3 bytes, rows top to bottom.
  virtual void Write(const std::vector<unsigned char>& rgb) = 0;
  // Finishes the output; throws std::runtime_error when it failed.
  virtual void Close() = 0;
};

// InputError for an odd width or height (yuv420p needs even ones) or a
// file name whose extension names no container MakeVideoSink writes.
void CheckVideoOutput(const std::string& out_path, int width, int height);

// Pipes raw RGB to ffmpeg (libx264, yuv420p) writing `out_path` (its folder
// created): ffmpeg writes an exclusive temporary beside it, renamed into
// place by a successful Close(), so a failed or killed render leaves the
// previous file and a symlink at `out_path` is replaced, never followed.
// Throws CheckVideoOutput's InputError, and std::runtime_error when ffmpeg
// is not on PATH or cannot be started.
std::unique_ptr<FrameSink> MakeVideoSink(const std::string& out_path, int width,
                                         int height, double fps);

// Writes DIR/frame_00000.png, frame_00001.png, ... (8-bit RGB PNG, one
// zlib-compressed IDAT, rows filtered with Sub), creating DIR and removing
// the frames a previous render left there (frame_<digits>.png only). Each file
// is written under a temporary name in DIR and renamed into place, so a killed
// render leaves no partial frame. Throws InputError for a size outside
// 1..8192, std::runtime_error naming the folder or file when DIR cannot be
// made or a frame cannot be written (Write).
std::unique_ptr<FrameSink> MakePngSink(const std::string& dir, int width,
                                       int height);

struct RenderOptions {
  std::string out;         // video file (used when frames_dir is empty)
  std::string frames_dir;  // non-empty: PNG frames here instead of a video
  double fps = 30.0;
  int width = 640, height = 480;
  std::string camera;  // "" = free camera on the model's centre
  GlBackend gl = GlBackend::kFromEnvironment;
};

struct RenderResult {
  RunStatus status = RunStatus::kOk;
  std::string message;
  long steps = 0;
  long frames = 0;
  double frame_fps = 0.0;  // 1 / (steps per frame * timestep): the video's
};

// Runs `spec` on a copy of `base` exactly as RunExperiment does (same
// environment settings, events, observer, controller rate, health and
// safety checks) and renders a frame every round(1 / (fps * dt)) steps, with
// the overlay: t, the primary metric's signal and its reference. Throws
// InputError for bad input (spec, camera, size, fps), NoGlBackendError when
// no GL context can be made, std::runtime_error when the output fails.
RenderResult RenderExperiment(const ExperimentSpec& spec, const mjModel* base,
                              const RenderOptions& o);

}  // namespace ortholab
