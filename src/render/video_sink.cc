// Video: raw RGB frames piped to ffmpeg, which writes a temporary renamed
// into place when it succeeded.
#include <fcntl.h>
#include <unistd.h>

#include <cctype>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/text.h"
#include "render/render.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

// ffmpeg's muxer for the file name's extension (any case); "" for another.
// ffmpeg writes a temporary, whose name cannot tell it the format.
std::string MuxerFor(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(c));
  static const char* const kMuxers[][2] = {
      {".mp4", "mp4"}, {".m4v", "mp4"}, {".mov", "mov"},  {".mkv", "matroska"},
      {".avi", "avi"}, {".flv", "flv"}, {".ts", "mpegts"}};
  for (const auto& m : kMuxers) {
    if (ext == m[0]) return m[1];
  }
  return "";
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
    // The folder is made as `run` makes its --out.
    const fs::path dir = fs::path(out_path).parent_path();
    std::error_code ec;
    if (!dir.empty()) fs::create_directories(dir, ec);
    if (ec) {
      throw std::runtime_error("cannot create " + dir.string() + ": " +
                               ec.message());
    }
    RemoveOrphanTemporaries(dir.empty() ? "." : dir.string());
    // ffmpeg writes through the descriptor of an exclusive temporary: no
    // name it is given can be an option, a protocol or a planted symlink.
    fd_ = CreateTemporaryFile(out_path, &tmp_);
    char size[64], rate[64];
    std::snprintf(size, sizeof(size), "%dx%d", width, height);
    std::snprintf(rate, sizeof(rate), "%.9g", fps);
    const std::string command =
        std::string(
            "ffmpeg -y -loglevel error -f rawvideo -pix_fmt rgb24 -s ") +
        size + " -r " + rate + " -i - -pix_fmt yuv420p -vcodec libx264 -f " +
        MuxerFor(out_path) + " file:/dev/fd/" + std::to_string(fd_);
    // A dead ffmpeg must fail the write, not kill the process with SIGPIPE.
    old_sigpipe_ = std::signal(SIGPIPE, SIG_IGN);
    // Inherited by ffmpeg only: close-on-exec again once it started.
    ::fcntl(fd_, F_SETFD, 0);
    pipe_ = ::popen(command.c_str(), "w");
    ::fcntl(fd_, F_SETFD, FD_CLOEXEC);
    if (!pipe_) {
      std::signal(SIGPIPE, old_sigpipe_);
      Discard();
      throw std::runtime_error("cannot start ffmpeg: " + command);
    }
  }
  ~VideoSink() override {
    if (pipe_) ::pclose(pipe_);
    if (!restored_) std::signal(SIGPIPE, old_sigpipe_);
    Discard();
  }
  void Write(const std::vector<unsigned char>& rgb) override {
    if (std::fwrite(rgb.data(), 1, rgb.size(), pipe_) != rgb.size()) {
      const int status = ::pclose(pipe_);
      pipe_ = nullptr;
      (void)status;
      Discard();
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
      Discard();
      throw std::runtime_error("ffmpeg failed writing " + out_path_ +
                               " (status " + std::to_string(status) + ")");
    }
    ::close(fd_);
    fd_ = -1;
    // rename(2) replaces a symlink at out_path itself, never its target.
    if (::rename(tmp_.c_str(), out_path_.c_str()) != 0) {
      const int err = errno;
      Discard();
      throw std::runtime_error("cannot write " + out_path_ + ": " +
                               std::strerror(err));
    }
    tmp_.clear();
  }

 private:
  // Closes and removes the temporary (a failed or unfinished video).
  void Discard() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    if (!tmp_.empty()) ::unlink(tmp_.c_str());
    tmp_.clear();
  }

  std::string out_path_, tmp_;
  int fd_ = -1;
  FILE* pipe_ = nullptr;
  void (*old_sigpipe_)(int) = SIG_DFL;
  bool restored_ = false;
};

}  // namespace

void CheckVideoOutput(const std::string& out_path, int width, int height) {
  if (width % 2 != 0 || height % 2 != 0) {
    throw InputError("", "--width/--height",
                     "a video needs an even width and height, got " +
                         std::to_string(width) + "x" + std::to_string(height) +
                         " (or use --frames DIR)");
  }
  if (MuxerFor(out_path).empty()) {
    throw InputError("--out", "",
                     "expected a video file ending in .mp4, .m4v, .mov, "
                     ".mkv, .avi, .flv or .ts, got " +
                         QuoteForMessage(out_path) + " (or use --frames DIR)");
  }
}

std::unique_ptr<FrameSink> MakeVideoSink(const std::string& out_path, int width,
                                         int height, double fps) {
  CheckVideoOutput(out_path, width, height);
  return std::make_unique<VideoSink>(out_path, width, height, fps);
}

}  // namespace ortholab
