// File helpers with the guarantees results need: a result file is either
// absent or complete (written under a temporary name, then renamed), and a
// temporary can never be redirected by someone else who can write the folder.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <ostream>
#include <stdexcept>
#include <string>

#include "core/input.h"

namespace ortholab {

// FNV-1a 64 (offset basis 14695981039346656037, prime 1099511628211) over
// bytes: the checksum result files record of each other. Not cryptographic:
// it detects edits, truncation and files of another run, not forgery.
class Fnv1a64 {
 public:
  void Update(const char* data, size_t size);
  void Update(const std::string& bytes) { Update(bytes.data(), bytes.size()); }
  uint64_t value() const { return hash_; }
  std::string Hex() const;  // 16 lowercase hex digits

 private:
  uint64_t hash_ = 14695981039346656037ull;
};
std::string Fnv1a64Hex(const std::string& bytes);
// Fnv1a64Hex of the file at `path`, read in blocks, with its size in
// *bytes; "" when it cannot be read.
std::string FileFnv1a64Hex(const std::string& path, uint64_t* bytes = nullptr);

// Temporaries are named PATH.tmp.<host>.<pid>.<random>: <host> is 8 hex
// digits naming this machine's kernel boot and pid namespace (so <pid> can
// be checked), <random> 6 letters or digits from getrandom(2). They are
// created with O_CREAT|O_EXCL|O_NOFOLLOW (a planted file or symlink of that
// name is never opened; another name is drawn) and get mode 0644 whatever
// the umask, the mode every ortholab output file has.
inline constexpr const char* kTempMarker = ".tmp.";

// A file or folder that could not be written, created, renamed or removed
// (a full disk, a file size limit, permissions): the tool's failure, never a
// run's result (a worker that meets one reports it and the command stops,
// exit 4).
class WriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Writes `content` to `path` atomically: a fresh temporary in the same
// folder, then rename(2), so a reader (or a rerun after kill -9) sees the
// old file, no file, or the whole new one; rename replaces a symlink at
// `path` itself, never its target. Not fsynced: an OS crash may lose it.
// Throws std::runtime_error on failure (the temporary is removed).
void WriteFileAtomic(const std::string& path, const std::string& content);

// A fresh temporary for `path` as above, for a writer that is another
// program (ffmpeg, through /dev/fd): its descriptor (close-on-exec) and
// name (*tmp). The caller renames it into place or unlinks it. Throws
// std::runtime_error.
int CreateTemporaryFile(const std::string& path, std::string* tmp);

class FdStreamBuf;

// The same for content too large to build in memory: stream into stream(),
// then Commit(). Destroyed without Commit(), it removes the temporary.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(const std::string& path);  // throws
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  std::ostream& stream() { return *out_; }
  const std::string& path() const { return path_; }
  // Writes what stream() buffers to the temporary; throws
  // std::runtime_error naming the file when a write failed.
  void Flush();
  // Bytes written so far and their FNV-1a 64 (hex); call Flush() first.
  uint64_t bytes() const;
  std::string Fnv1a64Hex() const;
  void Commit();  // Flush, close, rename; throws std::runtime_error

 private:
  void Discard();
  std::string path_, tmp_;
  int fd_ = -1;
  std::unique_ptr<FdStreamBuf> buf_;
  std::unique_ptr<std::ostream> out_;
};

// Removes the orphaned temporaries in `dir` (not recursive): entries named
// like ours (also the older PATH.tmp.<pid>.<n> form) that are either ours of
// this machine with no live process of that pid, or not modified for
// kOrphanTempAgeS. A live process's temporary is never removed: it has a
// live pid here, or (from another machine on a shared folder) it is written
// to far more often than that. Best effort: never throws. Returns how many
// it removed.
inline constexpr long kOrphanTempAgeS = 24 * 3600;
int RemoveOrphanTemporaries(const std::string& dir);

// True when `name` (a file name, no folder) has the form of a temporary of
// WriteFileAtomic or AtomicFileWriter, of this or an older version.
bool IsTemporaryName(const std::string& name);

// True when an executable named `program` is in a folder of $PATH.
bool ProgramOnPath(const std::string& program);

// JSON with two-space indent and a final newline; keys sorted (nlohmann's
// default object is ordered by key), so equal documents give equal bytes.
std::string DumpJson(const nlohmann::json& doc);

}  // namespace ortholab
