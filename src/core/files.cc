#include "core/files.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/error.h"

namespace ortholab {

void WriteFileAtomic(const std::string& path, const std::string& content) {
  static std::atomic<unsigned> counter{0};
  std::string tmp = path + ".tmp." + std::to_string(getpid()) + "." +
                    std::to_string(counter.fetch_add(1));
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw std::runtime_error("cannot write " + path + ": " +
                             std::strerror(errno));
  }
  size_t done = 0;
  while (done < content.size()) {
    ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw std::runtime_error("cannot write " + path + ": " +
                               std::strerror(err));
    }
    done += static_cast<size_t>(n);
  }
  // No fsync: rename after a complete write is atomic against the death of
  // the process (kill -9), which is what resumable sweeps need; fsync would
  // only add safety against an OS crash at the price of thousands of disk
  // flushes per sweep.
  if (::close(fd) != 0) {
    int err = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error("cannot write " + path + ": " +
                             std::strerror(err));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    int err = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error("cannot rename into " + path + ": " +
                             std::strerror(err));
  }
}

namespace {
std::string TempName(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  return path + ".tmp." + std::to_string(getpid()) + ".s" +
         std::to_string(counter.fetch_add(1));
}
}  // namespace

AtomicFileWriter::AtomicFileWriter(const std::string& path)
    : path_(path),
      tmp_(TempName(path)),
      out_(tmp_, std::ios::binary | std::ios::trunc) {
  if (!out_)
    throw std::runtime_error("cannot write " + path + ": " +
                             std::strerror(errno));
}

AtomicFileWriter::~AtomicFileWriter() {
  if (!committed_) {
    out_.close();
    ::unlink(tmp_.c_str());
  }
}

void AtomicFileWriter::Commit() {
  out_.flush();
  out_.close();
  if (out_.fail()) {
    ::unlink(tmp_.c_str());
    throw std::runtime_error("cannot write " + path_);
  }
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0) {
    int err = errno;
    ::unlink(tmp_.c_str());
    throw std::runtime_error("cannot rename into " + path_ + ": " +
                             std::strerror(err));
  }
  committed_ = true;
}

bool ProgramOnPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/bin:/bin";
  size_t start = 0;
  while (start <= dirs.size()) {
    size_t end = dirs.find(':', start);
    if (end == std::string::npos) end = dirs.size();
    std::string dir = dirs.substr(start, end - start);
    if (dir.empty()) dir = ".";
    if (::access((dir + "/" + program).c_str(), X_OK) == 0) return true;
    start = end + 1;
  }
  return false;
}

std::string DumpJson(const nlohmann::json& doc) { return doc.dump(2) + "\n"; }

}  // namespace ortholab
