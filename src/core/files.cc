#include "core/files.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <mutex>
#include <random>
#include <stdexcept>
#include <streambuf>
#include <thread>
#include <vector>

#include "core/error.h"

namespace ortholab {
namespace {

// Writes all of [data, data + size) to fd; 0 or the errno of the failure.
int WriteAll(int fd, const char* data, size_t size) {
  size_t done = 0;
  while (done < size) {
    ssize_t n = ::write(fd, data + done, size - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    done += static_cast<size_t>(n);
  }
  return 0;
}

std::string ReadSmallFile(const char* path) {
  std::string out;
  if (FILE* f = std::fopen(path, "re")) {
    char buf[256];
    size_t n = std::fread(buf, 1, sizeof buf, f);
    out.assign(buf, n);
    std::fclose(f);
  }
  return out;
}

// 8 hex digits naming the kernel boot and pid namespace this process runs
// in: two temporaries with equal tokens have pids of one process table, so
// a dead pid means an orphan. Falls back to the host name without /proc.
const std::string& HostToken() {
  static const std::string token = [] {
    std::string id = ReadSmallFile("/proc/sys/kernel/random/boot_id");
    char ns[128];
    ssize_t n = ::readlink("/proc/self/ns/pid", ns, sizeof ns);
    if (n > 0) id += "|" + std::string(ns, static_cast<size_t>(n));
    if (id.empty()) {
      char host[256] = {};
      ::gethostname(host, sizeof host - 1);
      id = host;
    }
    Fnv1a64 h;
    h.Update(id);
    char buf[9];
    std::snprintf(buf, sizeof buf, "%08x",
                  static_cast<unsigned>(h.value() & 0xffffffffu));
    return std::string(buf);
  }();
  return token;
}

// Six characters from [A-Za-z0-9], from the kernel's random source.
std::string RandomSuffix() {
  static const char kChars[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789";
  unsigned char bytes[6];
  size_t got = 0;
  while (got < sizeof bytes) {
    ssize_t n = ::getrandom(bytes + got, sizeof bytes - got, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += static_cast<size_t>(n);
  }
  if (got < sizeof bytes) {
    std::random_device rd;  // getrandom(2) unavailable: still unpredictable
    for (size_t i = got; i < sizeof bytes; ++i)
      bytes[i] = static_cast<unsigned char>(rd());
  }
  std::string s;
  for (unsigned char b : bytes) s += kChars[b % 62];
  return s;
}

// Creates a fresh temporary beside `path`; returns its descriptor and sets
// *tmp. Exclusive and without following a symlink, so nothing planted under
// a name can be written through; a taken name is retried with another.
int CreateTemporary(const std::string& path, std::string* tmp) {
  constexpr int kAttempts = 100;
  const std::string prefix =
      path + kTempMarker + HostToken() + "." + std::to_string(::getpid()) + ".";
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    *tmp = prefix + RandomSuffix();
    int fd = ::open(tmp->c_str(),
                    O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0) {
      if (errno == EEXIST || errno == EINTR) continue;
      throw WriteError("cannot write " + path + ": " + std::strerror(errno));
    }
    // 0644 whatever the umask: results are shared (a cluster's scratch
    // folder, a group's results), and every output file gets the same mode.
    if (::fchmod(fd, 0644) != 0) {
      int err = errno;
      ::close(fd);
      ::unlink(tmp->c_str());
      throw WriteError("cannot write " + path + ": " + std::strerror(err));
    }
    return fd;
  }
  throw WriteError("cannot write " + path +
                   ": every temporary name tried was taken");
}

bool AllDigits(const std::string& s, size_t max_len) {
  if (s.empty() || s.size() > max_len) return false;
  for (char c : s)
    if (c < '0' || c > '9') return false;
  return true;
}

struct TempNameParts {
  bool current = false;  // PATH.tmp.<host>.<pid>.<random>
  std::string host;
  long pid = 0;
};

bool ParseTempName(const std::string& name, TempNameParts* parts) {
  const size_t at = name.rfind(kTempMarker);
  if (at == std::string::npos || at == 0) return false;
  std::vector<std::string> fields;
  const std::string rest = name.substr(at + std::strlen(kTempMarker));
  for (size_t start = 0;;) {
    size_t dot = rest.find('.', start);
    fields.push_back(rest.substr(start, dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  if (fields.size() == 3) {
    const std::string& host = fields[0];
    const std::string& rnd = fields[2];
    bool ok = host.size() == 8 && AllDigits(fields[1], 10) && rnd.size() == 6;
    for (char c : host)
      ok = ok && ((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'));
    for (char c : rnd) ok = ok && std::isalnum(static_cast<unsigned char>(c));
    if (!ok) return false;
    parts->current = true;
    parts->host = host;
    parts->pid = std::strtol(fields[1].c_str(), nullptr, 10);
    return true;
  }
  if (fields.size() == 2) {
    // Older versions: PATH.tmp.<pid>.<n> and PATH.tmp.<pid>.s<n>.
    std::string counter = fields[1];
    if (!counter.empty() && counter[0] == 's') counter.erase(0, 1);
    if (!AllDigits(fields[0], 10) || !AllDigits(counter, 20)) return false;
    parts->current = false;
    return true;
  }
  return false;
}

}  // namespace

void Fnv1a64::Update(const char* data, size_t size) {
  for (size_t i = 0; i < size; ++i) {
    hash_ ^= static_cast<unsigned char>(data[i]);
    hash_ *= 1099511628211ull;
  }
}

std::string Fnv1a64::Hex() const {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx",
                static_cast<unsigned long long>(hash_));
  return buf;
}

std::string Fnv1a64Hex(const std::string& bytes) {
  Fnv1a64 h;
  h.Update(bytes);
  return h.Hex();
}

std::string FileFnv1a64Hex(const std::string& path, uint64_t* bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return "";
  Fnv1a64 h;
  uint64_t total = 0;
  std::vector<char> buf(1 << 16);
  for (;;) {
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      ::close(fd);
      return "";
    }
    if (n == 0) break;
    h.Update(buf.data(), static_cast<size_t>(n));
    total += static_cast<uint64_t>(n);
  }
  ::close(fd);
  if (bytes != nullptr) *bytes = total;
  return h.Hex();
}

void WriteFileAtomic(const std::string& path, const std::string& content) {
  std::string tmp;
  int fd = CreateTemporary(path, &tmp);
  if (int err = WriteAll(fd, content.data(), content.size()); err != 0) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw WriteError("cannot write " + path + ": " + std::strerror(err));
  }
  // No fsync: rename after a complete write is atomic against the death of
  // the process (kill -9), which is what resumable sweeps need; fsync would
  // only add safety against an OS crash at the price of thousands of disk
  // flushes per sweep.
  if (::close(fd) != 0) {
    int err = errno;
    ::unlink(tmp.c_str());
    throw WriteError("cannot write " + path + ": " + std::strerror(err));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    int err = errno;
    ::unlink(tmp.c_str());
    throw WriteError("cannot rename into " + path + ": " + std::strerror(err));
  }
}

// FNV-1a 64 of a stream of chunks. The first is hashed at once; later ones
// (a long file such as a trace) on a second thread, since FNV-1a takes a
// serial multiply per byte, about as long as making the text. Bounded: Add
// waits while kMaxPending bytes are queued.
class ChunkHash {
 public:
  ChunkHash() = default;
  ChunkHash(const ChunkHash&) = delete;
  ChunkHash& operator=(const ChunkHash&) = delete;
  ~ChunkHash() {
    if (!worker_.joinable()) return;
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    worker_.join();
  }
  void Add(const char* data, size_t size) {
    if (!started_) {
      started_ = true;  // the first chunk: most files have only one
      hash_.Update(data, size);
      return;
    }
    std::unique_lock<std::mutex> lock(mu_);
    if (!worker_.joinable()) worker_ = std::thread([this] { Work(); });
    cv_.wait(lock, [&] { return pending_.size() < kMaxPending; });
    pending_.insert(pending_.end(), data, data + size);
    cv_.notify_all();
  }
  // The hash of every chunk added so far.
  Fnv1a64 Result() const {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return pending_.empty() && !busy_; });
    return hash_;
  }

 private:
  static constexpr size_t kMaxPending = size_t{1} << 20;
  void Work() {
    std::vector<char> chunk;
    std::unique_lock<std::mutex> lock(mu_);
    for (;;) {
      cv_.wait(lock, [&] { return stop_ || !pending_.empty(); });
      if (pending_.empty()) return;  // stopping, nothing left
      chunk.swap(pending_);
      pending_.clear();
      busy_ = true;
      lock.unlock();
      cv_.notify_all();  // room for the writer
      hash_.Update(chunk.data(), chunk.size());
      lock.lock();
      busy_ = false;
      cv_.notify_all();
    }
  }
  bool started_ = false;  // writer's thread only
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  std::vector<char> pending_;  // bytes for the worker, in order
  bool busy_ = false, stop_ = false;
  Fnv1a64 hash_;  // the worker's while busy_
  std::thread worker_;
};

// An output stream buffer over a descriptor that hashes what it writes.
class FdStreamBuf : public std::streambuf {
 public:
  explicit FdStreamBuf(int fd) : fd_(fd), buffer_(kBufferSize) {
    setp(buffer_.data(), buffer_.data() + buffer_.size());
  }
  int error() const { return error_; }
  uint64_t bytes() const { return bytes_; }
  Fnv1a64 hash() const { return hash_.Result(); }
  // Writes the buffered bytes; false once any write failed.
  bool Drain() {
    const size_t n = static_cast<size_t>(pptr() - pbase());
    if (n > 0) Put(pbase(), n);
    setp(buffer_.data(), buffer_.data() + buffer_.size());
    return error_ == 0;
  }

 protected:
  int_type overflow(int_type ch) override {
    if (!Drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(ch, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(ch);
      pbump(1);
    }
    return traits_type::not_eof(ch);
  }
  int sync() override { return Drain() ? 0 : -1; }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    const size_t size = static_cast<size_t>(n);
    if (size <= static_cast<size_t>(epptr() - pptr())) {
      std::memcpy(pptr(), s, size);
      pbump(static_cast<int>(size));
      return n;
    }
    if (!Drain()) return 0;
    if (size < buffer_.size()) {
      std::memcpy(pptr(), s, size);
      pbump(static_cast<int>(size));
      return n;
    }
    Put(s, size);  // large blocks go straight through
    return error_ == 0 ? n : 0;
  }

 private:
  static constexpr size_t kBufferSize = 1 << 16;
  void Put(const char* data, size_t size) {
    if (error_ != 0) return;
    error_ = WriteAll(fd_, data, size);
    if (error_ == 0) {
      hash_.Add(data, size);
      bytes_ += size;
    }
  }
  int fd_;
  std::vector<char> buffer_;
  int error_ = 0;
  uint64_t bytes_ = 0;
  ChunkHash hash_;
};

AtomicFileWriter::AtomicFileWriter(const std::string& path) : path_(path) {
  fd_ = CreateTemporary(path, &tmp_);
  buf_ = std::make_unique<FdStreamBuf>(fd_);
  out_ = std::make_unique<std::ostream>(buf_.get());
}

AtomicFileWriter::~AtomicFileWriter() { Discard(); }

void AtomicFileWriter::Discard() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!tmp_.empty()) ::unlink(tmp_.c_str());
  tmp_.clear();
}

void AtomicFileWriter::Flush() {
  out_->flush();
  if (buf_->error() != 0 || out_->fail()) {
    int err = buf_->error() != 0 ? buf_->error() : EIO;
    throw WriteError("cannot write " + path_ + ": " + std::strerror(err));
  }
}

uint64_t AtomicFileWriter::bytes() const { return buf_->bytes(); }

std::string AtomicFileWriter::Fnv1a64Hex() const { return buf_->hash().Hex(); }

void AtomicFileWriter::Commit() {
  if (tmp_.empty()) throw WriteError("cannot write " + path_);
  try {
    Flush();
  } catch (...) {
    Discard();
    throw;
  }
  int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    int err = errno;
    Discard();
    throw WriteError("cannot write " + path_ + ": " + std::strerror(err));
  }
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0) {
    int err = errno;
    Discard();
    throw WriteError("cannot rename into " + path_ + ": " + std::strerror(err));
  }
  tmp_.clear();
}

int CreateTemporaryFile(const std::string& path, std::string* tmp) {
  return CreateTemporary(path, tmp);
}

bool IsTemporaryName(const std::string& name) {
  TempNameParts parts;
  return ParseTempName(name, &parts);
}

int RemoveOrphanTemporaries(const std::string& dir) {
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) return 0;
  const std::time_t now = std::time(nullptr);
  int removed = 0;
  while (const dirent* e = ::readdir(d)) {
    const std::string name = e->d_name;
    TempNameParts parts;
    if (!ParseTempName(name, &parts)) continue;
    const std::string path = dir + "/" + name;
    struct stat st;
    if (::lstat(path.c_str(), &st) != 0) continue;
    if (!S_ISREG(st.st_mode) && !S_ISLNK(st.st_mode)) continue;
    bool orphan = now - st.st_mtime > kOrphanTempAgeS;
    if (!orphan && parts.current && parts.host == HostToken() &&
        parts.pid > 0) {
      // No such process here: its writer died without cleaning up.
      orphan = ::kill(static_cast<pid_t>(parts.pid), 0) != 0 && errno == ESRCH;
    }
    if (orphan && ::unlink(path.c_str()) == 0) ++removed;
  }
  ::closedir(d);
  return removed;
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
