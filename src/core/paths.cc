#include "core/paths.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace ortholab {

namespace fs = std::filesystem;

std::string DirName(const std::string& path) {
  fs::path p = fs::path(path).parent_path();
  return p.empty() ? "." : p.string();
}

namespace {

// ResolveSpecPath's lookup; `data_dir` is called only when the spec's
// folders and the current folder do not hold `path`.
template <typename DataDirFn>
std::string Resolve(const std::string& path, const std::string& spec_dir,
                    const DataDirFn& data_dir) {
  std::error_code ec;
  fs::path p(path);
  if (p.is_absolute()) return fs::exists(p, ec) ? path : "";
  fs::path dir = fs::absolute(spec_dir.empty() ? "." : spec_dir, ec);
  for (fs::path d = dir;; d = d.parent_path()) {
    if (fs::exists(d / p, ec)) return (d / p).lexically_normal().string();
    if (d == d.parent_path() || d.empty()) break;
  }
  if (fs::exists(p, ec)) return p.string();
  const std::string data = data_dir();
  if (!data.empty() && fs::exists(fs::path(data) / p, ec)) {
    return (fs::path(data) / p).string();
  }
  return "";
}

}  // namespace

std::string ResolveSpecPath(const std::string& path,
                            const std::string& spec_dir) {
  return Resolve(path, spec_dir, [] { return DataDir(); });
}

std::string ResolveSpecPath(const std::string& path,
                            const std::string& spec_dir,
                            const std::string& data_dir) {
  return Resolve(path, spec_dir, [&] { return data_dir; });
}

std::string DataDir() {
  const char* env = std::getenv("ORTHOLAB_DATA_DIR");
  if (env != nullptr && *env != '\0') return env;
  std::error_code ec;
  const fs::path exe_dir = fs::read_symlink("/proc/self/exe", ec).parent_path();
  if (ec || exe_dir.empty()) return "";
  // A build tree: the marker's first line is the source root. Looked at
  // first: a build tree has a share/ortholab of its own (the schemas), which
  // is not the data folder.
  std::ifstream marker(exe_dir / "ortholab-build-tree");
  std::string source_root;
  if (std::getline(marker, source_root) && !source_root.empty() &&
      fs::is_directory(source_root, ec)) {
    return source_root;
  }
  const fs::path installed =
      (exe_dir / ".." / "share" / "ortholab").lexically_normal();
  if (fs::is_directory(installed, ec)) return installed.string();
  return "";
}

}  // namespace ortholab
