// Fixed-size records of doubles kept for a second pass over a long trace:
// in memory up to a fixed size, then in a temporary file that is unlinked
// as soon as it is created (so nothing is left behind, even after kill -9).
// Its pages live in the page cache, not in the process's resident memory.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

namespace ortholab {

class SpillStore {
 public:
  // Bytes held in memory before the records go to a file, and the size of
  // the write buffer after that.
  static constexpr size_t kDefaultMemoryBytes = size_t{4} << 20;

  // `record_size` doubles per record. The file is created in $TMPDIR, else
  // /tmp, the first time the records outgrow `memory_bytes`.
  explicit SpillStore(size_t record_size,
                      size_t memory_bytes = kDefaultMemoryBytes);
  ~SpillStore();
  SpillStore(const SpillStore&) = delete;
  SpillStore& operator=(const SpillStore&) = delete;

  // Throws std::runtime_error when the file cannot be created or written
  // (a full disk, say).
  void Append(const double* record) {
    if (n_ - file_records_ == buffer_records_) Grow();
    double* to = buffer_.get() + (n_ - file_records_) * rec_;
    for (size_t i = 0; i < rec_; ++i) to[i] = record[i];
    ++n_;
  }
  size_t size() const { return n_; }
  size_t record_size() const { return rec_; }
  bool on_disk() const { return fd_ >= 0; }
  // The bytes of the memory buffer now: at most kFirstBytes until the
  // records outgrow them, then memory_bytes.
  size_t buffer_bytes() const {
    return buffer_records_ * rec_ * sizeof(double);
  }
  // The first buffer's size: a short run (a sweep's 10-step variant) fills
  // a few KiB from the heap, never faulting in (and zeroing) a huge page.
  static constexpr size_t kFirstBytes = size_t{64} << 10;
  // Copies records [begin, begin + count) to `out` (count * record_size()
  // doubles). Throws std::runtime_error on a read error.
  void Read(size_t begin, size_t count, double* out) const;

 private:
  // Allocates the first buffer on first use, then the whole one (copying
  // the records over), then flushes a full one to the file.
  void Grow();
  void Flush();

  size_t rec_;
  size_t cap_records_;
  size_t buffer_records_ = 0;  // the buffer's capacity in records
  // Records [file_records_, n_). The first from the heap; the whole one
  // mapped but not written, so pages not yet written are not resident. A
  // mapping of 2 MiB or more is marked for transparent huge pages: filling
  // 4 MiB in 4 KiB pages costs a thousand page faults, about 1 % of a 200 s
  // run.
  struct Unmap {
    size_t bytes;  // 0: from new[]
    void operator()(double* p) const;
  };
  std::unique_ptr<double[], Unmap> buffer_;
  int fd_ = -1;
  size_t n_ = 0;
  size_t file_records_ = 0;  // records already in the file
};

}  // namespace ortholab
