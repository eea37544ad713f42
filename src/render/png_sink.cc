// PNG frames: an 8-bit RGB encoder (zlib) and the sink writing one file a
// frame.
#include <zlib.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "render/render.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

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
    if (width < 1 || height < 1 || width > kMaxImageSize ||
        height > kMaxImageSize) {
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
    RemovePreviousFrames();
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
  // A previous render's frames (only names this sink writes,
  // frame_<5 or more digits>.png, of files or symlinks: nothing else), so
  // the folder holds this run's frames alone.
  void RemovePreviousFrames() const {
    std::error_code ec;
    std::vector<fs::path> old;
    for (const auto& e : fs::directory_iterator(dir_, ec)) {
      const std::string name = e.path().filename().string();
      const bool numbered =
          name.size() >= 15 && name.rfind("frame_", 0) == 0 &&
          name.compare(name.size() - 4, 4, ".png") == 0 &&
          name.find_first_not_of("0123456789", 6) == name.size() - 4;
      std::error_code type_ec;
      const fs::file_status st = e.symlink_status(type_ec);
      if (numbered && !type_ec &&
          (fs::is_regular_file(st) || fs::is_symlink(st)))
        old.push_back(e.path());
    }
    if (ec) {
      throw std::runtime_error("cannot list frames folder " + dir_ + ": " +
                               ec.message());
    }
    for (const fs::path& p : old) {
      if (!fs::remove(p, ec) && ec) {
        throw std::runtime_error("cannot remove the previous frame " +
                                 p.string() + ": " + ec.message());
      }
    }
  }

  std::string dir_;
  int width_, height_;
  long count_ = 0;
};

}  // namespace

std::unique_ptr<FrameSink> MakePngSink(const std::string& dir, int width,
                                       int height) {
  return std::make_unique<PngSink>(dir, width, height);
}

}  // namespace ortholab
