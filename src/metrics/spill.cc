#include "metrics/spill.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>
#include <utility>

namespace ortholab {
namespace {

[[noreturn]] void Fail(const std::string& what) {
  throw std::runtime_error("metrics spill file: " + what + ": " +
                           std::strerror(errno));
}

}  // namespace

SpillStore::SpillStore(size_t record_size, size_t memory_bytes)
    : rec_(std::max<size_t>(record_size, 1)),
      cap_records_(std::max<size_t>(memory_bytes / sizeof(double) / rec_, 1)) {}

SpillStore::~SpillStore() {
  if (fd_ >= 0) close(fd_);
}

void SpillStore::Unmap::operator()(double* p) const {
  if (p == nullptr) return;
  if (bytes > 0) {
    munmap(p, bytes);
  } else {
    delete[] p;
  }
}

void SpillStore::Grow() {
  const size_t first_records =
      std::max<size_t>(kFirstBytes / sizeof(double) / rec_, 1);
  if (!buffer_ && first_records < cap_records_) {
    buffer_ = std::unique_ptr<double[], Unmap>(new double[first_records * rec_],
                                               Unmap{0});
    buffer_records_ = first_records;
  } else if (buffer_records_ < cap_records_) {
    const size_t bytes = cap_records_ * rec_ * sizeof(double);
    void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE,
                   MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    constexpr size_t kHugePage = size_t{2} << 20;
    if (bytes >= kHugePage) madvise(p, bytes, MADV_HUGEPAGE);  // advice only
    std::unique_ptr<double[], Unmap> whole(static_cast<double*>(p),
                                           Unmap{bytes});
    if (buffer_) {
      std::copy(buffer_.get(), buffer_.get() + (n_ - file_records_) * rec_,
                whole.get());
    }
    buffer_ = std::move(whole);
    buffer_records_ = cap_records_;
  } else {
    Flush();
  }
}

void SpillStore::Flush() {
  if (fd_ < 0) {
    const char* dir = std::getenv("TMPDIR");
    std::string path =
        std::string(dir && *dir ? dir : "/tmp") + "/ortholab-spill-XXXXXX";
    fd_ = mkostemp(path.data(), O_CLOEXEC);
    if (fd_ < 0) Fail("cannot create " + path);
    unlink(path.c_str());  // only the descriptor keeps it
  }
  const char* p = reinterpret_cast<const char*>(buffer_.get());
  size_t left = (n_ - file_records_) * rec_ * sizeof(double);
  off_t at = static_cast<off_t>(file_records_ * rec_ * sizeof(double));
  while (left > 0) {
    ssize_t w = pwrite(fd_, p, left, at);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) Fail("cannot write");
    p += w;
    at += w;
    left -= static_cast<size_t>(w);
  }
  file_records_ = n_;
}

void SpillStore::Read(size_t begin, size_t count, double* out) const {
  if (begin + count > n_) {
    throw std::logic_error("metrics spill file: read past the end");
  }
  // The part already in the file.
  if (begin < file_records_) {
    const size_t from_file = std::min(count, file_records_ - begin);
    char* p = reinterpret_cast<char*>(out);
    size_t left = from_file * rec_ * sizeof(double);
    off_t at = static_cast<off_t>(begin * rec_ * sizeof(double));
    while (left > 0) {
      ssize_t r = pread(fd_, p, left, at);
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) Fail("cannot read");
      p += r;
      at += r;
      left -= static_cast<size_t>(r);
    }
    out += from_file * rec_;
    begin += from_file;
    count -= from_file;
  }
  // The rest from the buffer.
  if (count > 0) {
    const double* src = buffer_.get() + (begin - file_records_) * rec_;
    std::copy(src, src + count * rec_, out);
  }
}

}  // namespace ortholab
