#include "core/paths.h"

#include <filesystem>

namespace ortholab {

namespace fs = std::filesystem;

std::string DirName(const std::string& path) {
  fs::path p = fs::path(path).parent_path();
  return p.empty() ? "." : p.string();
}

std::string ResolveSpecPath(const std::string& path,
                            const std::string& spec_dir) {
  std::error_code ec;
  fs::path p(path);
  if (p.is_absolute()) return fs::exists(p, ec) ? path : "";
  fs::path dir = fs::absolute(spec_dir.empty() ? "." : spec_dir, ec);
  for (fs::path d = dir;; d = d.parent_path()) {
    if (fs::exists(d / p, ec)) return (d / p).lexically_normal().string();
    if (d == d.parent_path() || d.empty()) break;
  }
  if (fs::exists(p, ec)) return p.string();
#ifdef ORTHOLAB_SOURCE_DIR
  fs::path src = fs::path(ORTHOLAB_SOURCE_DIR) / p;
  if (fs::exists(src, ec)) return src.string();
#endif
  return "";
}

}  // namespace ortholab
