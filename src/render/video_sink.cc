// Video: raw RGB frames piped to ffmpeg.
#include <csignal>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/text.h"
#include "render/render.h"

namespace ortholab {
namespace {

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

}  // namespace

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

}  // namespace ortholab
