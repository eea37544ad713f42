#include "report/identity.h"

#include <mujoco/mujoco.h>
#include <ortholab/version.h>
#include <strings.h>
#include <tinyxml2.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>

#include "controllers/plugins.h"
#include "controllers/registry.h"
#include "core/error.h"
#include "core/files.h"
#include "core/json_path.h"
#include "core/paths.h"
#include "ortholab_version.h"
#include "qp/alglib_qp.h"
#include "qp/kernel_isa.h"

#ifndef ORTHOLAB_BUILD_TYPE
#define ORTHOLAB_BUILD_TYPE "unknown"
#endif

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using tinyxml2::XMLDocument;
using tinyxml2::XMLElement;
using tinyxml2::XMLNode;

// MuJoCo's mjuu_getfiledir: the folder part with its trailing '/', or "".
std::string MujocoFileDir(const std::string& file) {
  const size_t last = file.find_last_of("/\\");
  return last == std::string::npos ? "" : file.substr(0, last + 1);
}

bool MujocoIsAbsolute(const std::string& path) {
  return !path.empty() && (path[0] == '/' || path[0] == '\\' ||
                           path.find(":/") != std::string::npos ||
                           path.find(":\\") != std::string::npos);
}

std::string Normalized(const std::string& path) {
  return fs::path(path).lexically_normal().string();
}

// MuJoCo's mjuu_makefullname, and the same path relative to the model.
ModelFile AssetFile(const std::string& model_dir, const std::string& dir,
                    const std::string& file) {
  if (MujocoIsAbsolute(file)) return {Normalized(file), file};
  if (MujocoIsAbsolute(dir)) return {Normalized(dir + file), dir + file};
  return {Normalized(dir + file), model_dir + dir + file};
}

void LoadXml(XMLDocument* doc, const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw InputError(path, "", "cannot read: no such file");
  if (doc->LoadFile(path.c_str()) != tinyxml2::XML_SUCCESS)
    throw InputError(path, "",
                     std::string("cannot parse as XML: ") + doc->ErrorStr());
}

// Expands <include> elements in place as MuJoCo 2.2.2's mjIncludeXML does
// (the included root's children replace the element; every path relative to
// the main model's folder), adding each file to `out`. Returns the element
// to continue after. What MuJoCo refuses (a file included twice, an empty
// one) is an InputError: the model would not load.
XMLElement* ExpandIncludes(XMLElement* elem, const std::string& model_dir,
                           std::vector<std::string>* included,
                           std::vector<ModelFile>* out) {
  if (strcasecmp(elem->Value(), "include") != 0) {
    for (XMLElement* child = elem->FirstChildElement(); child != nullptr;) {
      child = ExpandIncludes(child, model_dir, included, out);
      if (child != nullptr) child = child->NextSiblingElement();
    }
    return elem;
  }
  const char* attr = elem->Attribute("file");
  const std::string name = attr != nullptr ? attr : "";
  const std::string path = model_dir + name;
  const std::string& model = included->front();
  if (name.empty())
    throw InputError(model, "", "an <include> without a file attribute");
  for (const auto& f : *included) {
    if (strcasecmp(f.c_str(), path.c_str()) == 0)
      throw InputError(model, "", "includes " + path + " twice");
  }
  included->push_back(path);
  out->push_back({Normalized(name), path});
  XMLDocument doc;
  LoadXml(&doc, path);
  XMLElement* root = doc.RootElement();
  if (root == nullptr || root->FirstChildElement() == nullptr)
    throw InputError(path, "", "an empty include file");
  XMLNode* parent = elem->Parent();
  XMLElement* first = nullptr;
  XMLNode* at = elem;
  for (XMLElement* e = root->FirstChildElement(); e != nullptr;
       e = e->NextSiblingElement()) {
    at = parent->InsertAfterChild(at, e->DeepClone(parent->GetDocument()));
    if (first == nullptr) first = at->ToElement();
  }
  parent->DeleteChild(elem);
  return ExpandIncludes(first, model_dir, included, out);
}

std::string StripPath(const std::string& file) {
  const size_t last = file.find_last_of("/\\");
  return last == std::string::npos ? file : file.substr(last + 1);
}

std::string WithSlash(std::string dir) {
  if (!dir.empty() && dir.back() != '/' && dir.back() != '\\') dir += '/';
  return dir;
}

// The hardware path the numerical kernels take: the QP kernels' path chosen
// at run time (qp/kernel_isa.h: "portable" or "avx2+fma"), then the
// compile-time target.
std::string IsaName() {
  std::string isa = KernelIsaName(ActiveKernelIsa());
#if defined(__x86_64__)
  isa += " x86_64";
#elif defined(__aarch64__)
  isa += " aarch64";
#endif
#if defined(__AVX512F__)
  isa += "+avx512f";
#endif
#if defined(__AVX2__)
  isa += "+avx2";
#endif
#if defined(__FMA__)
  isa += "+fma";
#endif
#if defined(__AVX__)
  isa += "+avx";
#endif
#if defined(__SSE4_2__)
  isa += "+sse4.2";
#endif
  return isa;
}

std::string Compiler() {
#if defined(__clang__)
  return std::string("clang ") + __clang_version__;
#elif defined(__GNUC__)
  return std::string("gcc ") + __VERSION__;
#else
  return "unknown";
#endif
}

// `name` (as the spec wrote it) joined with a model file's own name.
std::string UnderModel(const std::string& model_name,
                       const std::string& file_name) {
  if (MujocoIsAbsolute(file_name)) return file_name;
  return Normalized((fs::path(model_name).parent_path() / file_name).string());
}

class IdentityBuilder {
 public:
  IdentityBuilder(const ExperimentSpec& spec, IdentityCache* cache)
      : spec_(spec), cache_(cache), dir_(DirName(spec.file)) {}

  Json Build() {
    Json id = BuildIdentity();
    Model(spec_.model, spec_.model_path);
    for (size_t i = 0; i < spec_.reference.size(); ++i)
      Signal(spec_.reference[i]);
    if (spec_.joint_reference) {
      for (const JointReference& j : spec_.joint_reference->joints) {
        Signal(j.q);
        if (j.qd) Signal(*j.qd);
        if (j.qdd) Signal(*j.qdd);
      }
    }
    if (spec_.environment.hand)
      for (const SignalSpec& s : spec_.environment.hand->path) Signal(s);
    for (const auto& p : spec_.plugins) {
      const std::string resolved = ResolveSpecPath(p, dir_);
      if (resolved.empty())
        throw InputError(spec_.file, "plugins", "no such plugin file " + p);
      Plugin(p, resolved);
    }
    Controllers(ControllerSpecToJson(spec_.controller), "controller");
    // The spec files "extends" merged in, named from the spec's folder.
    for (const std::string& f : spec_.extends_files) {
      const fs::path rel = fs::path(f).lexically_relative(dir_);
      File(rel.empty() ? f : rel.string(), f);
    }
    id["files"] = files_;
    id["plugins"] = plugins_;
    if (!modules_.empty()) id["modules"] = modules_;
    return id;
  }

 private:
  // A model file and every file it reads; a file that is no MJCF alone.
  void Model(const std::string& name, const std::string& path) {
    for (const ModelFile& f : cache_->ModelFiles(path))
      File(UnderModel(name, f.name), f.path);
  }
  void File(const std::string& name, const std::string& path) {
    files_[name] = cache_->Hash(path);
  }
  void Signal(const SignalSpec& s) {
    if (s.type != "csv") return;
    const std::string resolved = ResolveSpecPath(s.file, dir_);
    if (resolved.empty())
      throw InputError(spec_.file, "", "no such file " + s.file);
    File(s.file, resolved);
  }
  void Plugin(const std::string& name, const std::string& path) {
    std::error_code ec;
    const std::string canonical = fs::canonical(path, ec).string();
    if (ec) throw InputError(path, "", "cannot read: " + ec.message());
    if (!plugin_names_.emplace(canonical, name).second) return;
    Json types = Json::array();
    for (const ControllerEntry& e : ControllerRegistry())
      if (e.source == canonical) types.push_back(e.type);
    plugins_[name] = {{"fnv1a64", cache_->Hash(canonical)},
                      {"abi_version", ORTHOLAB_PLUGIN_ABI_VERSION},
                      {"controllers", types}};
    if (auto py = FindPythonPlugin(canonical)) PythonPlugin(name, *py);
  }
  // A .py plugin's code is also what it imported from its folder, the
  // interpreter that runs it and the module that embeds that.
  void PythonPlugin(const std::string& name, const PythonPluginInfo& py) {
    Json sources = Json::object();
    const fs::path folder = fs::path(py.path).parent_path();
    for (size_t i = 1; i < py.sources.size(); ++i)
      sources[fs::path(py.sources[i]).lexically_relative(folder).string()] =
          cache_->Hash(py.sources[i]);
    plugins_[name]["python"] = py.runtime;
    plugins_[name]["imports"] = sources;
    if (!py.module.empty()) Module(py.module);
  }
  // A module this build loads on demand, named by its file name.
  void Module(const std::string& path) {
    std::error_code ec;
    const std::string canonical = fs::canonical(path, ec).string();
    if (ec) throw InputError(path, "", "cannot read: " + ec.message());
    modules_[fs::path(canonical).filename().string()] = {
        {"fnv1a64", cache_->Hash(canonical)}};
  }
  // Every controller spec in `j` (an admittance's inner one too): its
  // plugin, and the files its declared file fields name.
  void Controllers(const Json& j, const std::string& path) {
    if (j.is_array()) {
      for (size_t i = 0; i < j.size(); ++i)
        Controllers(j[i], JoinPath(path, std::to_string(i)));
      return;
    }
    if (!j.is_object()) return;
    // The reference QP solver is code outside this binary, loaded on demand.
    if (auto s = j.find("qp_solver");
        s != j.end() && s->is_string() && *s == "alglib")
      Module(AlglibModuleFile());
    const ControllerEntry* entry = nullptr;
    if (j.contains("type") && j["type"].is_string())
      entry = FindController(j["type"].get<std::string>());
    if (entry != nullptr) {
      if (entry->source != "built-in" && !plugin_names_.count(entry->source))
        Plugin(fs::path(entry->source).filename().string(), entry->source);
      for (const FieldDoc& f : entry->fields) {
        if (!f.file) continue;
        const Json* v = FindAtPath(j, f.name);
        if (v == nullptr || !v->is_string() || v->get<std::string>().empty())
          continue;
        const std::string name = v->get<std::string>();
        const std::string resolved = ResolveSpecPath(name, dir_);
        if (resolved.empty())
          throw InputError(spec_.file, JoinPath(path, f.name),
                           "no such file " + name);
        Model(name, resolved);
      }
    }
    for (auto it = j.begin(); it != j.end(); ++it)
      Controllers(*it, JoinPath(path, it.key()));
  }
  static const Json* FindAtPath(const Json& j, const std::string& dotted) {
    const Json* at = &j;
    size_t start = 0;
    for (;;) {
      const size_t dot = dotted.find('.', start);
      const std::string key = dotted.substr(start, dot - start);
      if (!at->is_object() || !at->contains(key)) return nullptr;
      at = &(*at)[key];
      if (dot == std::string::npos) return at;
      start = dot + 1;
    }
  }

  const ExperimentSpec& spec_;
  IdentityCache* cache_;
  const std::string dir_;
  Json files_ = Json::object();
  Json plugins_ = Json::object();
  Json modules_ = Json::object();
  std::map<std::string, std::string> plugin_names_;  // canonical -> name
};

// "a, b" of at most `n` names, "..." after.
std::string NameList(const std::vector<std::string>& names, size_t n) {
  std::string out;
  for (size_t i = 0; i < names.size() && i < n; ++i)
    out += (i ? ", " : "") + names[i];
  if (names.size() > n) out += ", ...";
  return out;
}

void CompareMaps(const Json& stored, const Json& current,
                 const std::string& prefix, std::vector<std::string>* out) {
  const Json empty = Json::object();
  const Json& a = stored.is_object() ? stored : empty;
  const Json& b = current.is_object() ? current : empty;
  for (auto it = b.begin(); it != b.end(); ++it) {
    if (!a.contains(it.key()))
      out->push_back(prefix + it.key() + " added");
    else if (a[it.key()] != *it)
      out->push_back(prefix + it.key() + " changed");
  }
  for (auto it = a.begin(); it != a.end(); ++it)
    if (!b.contains(it.key())) out->push_back(prefix + it.key() + " removed");
}

}  // namespace

std::vector<ModelFile> ListModelFiles(const std::string& mjcf_path) {
  std::vector<ModelFile> out = {{Normalized(StripPath(mjcf_path)), mjcf_path}};
  XMLDocument doc;
  LoadXml(&doc, mjcf_path);
  XMLElement* root = doc.RootElement();
  if (root == nullptr || strcasecmp(root->Value(), "mujoco") != 0) return out;
  const std::string model_dir = MujocoFileDir(mjcf_path);
  std::vector<std::string> included = {mjcf_path};
  ExpandIncludes(root, model_dir, &included, &out);
  // Every <compiler> applies before any asset loads; a later one overrides.
  std::string meshdir, texturedir;
  bool strippath = false;
  for (XMLElement* c = root->FirstChildElement("compiler"); c != nullptr;
       c = c->NextSiblingElement("compiler")) {
    if (const char* v = c->Attribute("meshdir")) meshdir = v;
    if (const char* v = c->Attribute("texturedir")) texturedir = v;
    if (const char* v = c->Attribute("strippath"))
      strippath = std::string(v) == "true";
  }
  meshdir = WithSlash(meshdir);
  texturedir = WithSlash(texturedir);
  auto add = [&](const std::string& dir, const char* file) {
    if (file == nullptr || *file == '\0') return;
    out.push_back(AssetFile(model_dir, dir,
                            strippath ? StripPath(file) : std::string(file)));
  };
  for (XMLElement* a = root->FirstChildElement("asset"); a != nullptr;
       a = a->NextSiblingElement("asset")) {
    for (XMLElement* e = a->FirstChildElement(); e != nullptr;
         e = e->NextSiblingElement()) {
      const std::string kind = e->Value();
      if (kind == "mesh" || kind == "hfield" || kind == "skin") {
        add(meshdir, e->Attribute("file"));
      } else if (kind == "texture") {
        for (const char* key : {"file", "fileright", "fileleft", "fileup",
                                "filedown", "filefront", "fileback"})
          add(texturedir, e->Attribute(key));
      }
    }
  }
  return out;
}

std::string IdentityCache::Hash(const std::string& path) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (auto it = hashes_.find(path); it != hashes_.end()) return it->second;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw InputError(path, "",
                     std::string("cannot read: ") + std::strerror(errno));
  Fnv1a64 h;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h.Update(buf.data(), static_cast<size_t>(in.gcount()));
  }
  if (in.bad()) throw InputError(path, "", "cannot read");
  std::lock_guard<std::mutex> lock(mu_);
  return hashes_.emplace(path, h.Hex()).first->second;
}

std::vector<ModelFile> IdentityCache::ModelFiles(const std::string& path) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (auto it = models_.find(path); it != models_.end()) return it->second;
  }
  std::vector<ModelFile> files = ListModelFiles(path);
  std::lock_guard<std::mutex> lock(mu_);
  return models_.emplace(path, std::move(files)).first->second;
}

Json BuildIdentity() {
  return {{"ortholab",
           {{"version", ORTHOLAB_VERSION},
            {"git_commit", ORTHOLAB_GIT_COMMIT},
            {"compiler", Compiler()},
            {"build_type", ORTHOLAB_BUILD_TYPE},
            {"isa", IsaName()}}},
          {"mujoco", mj_versionString()},
          {"files", Json::object()},
          {"plugins", Json::object()}};
}

Json RunIdentity(const ExperimentSpec& spec, IdentityCache* cache) {
  IdentityCache local;
  return IdentityBuilder(spec, cache != nullptr ? cache : &local).Build();
}

std::vector<std::string> IdentityDifferences(const Json& stored,
                                             const Json& current) {
  std::vector<std::string> out;
  if (stored == current) return out;
  if (!stored.is_object()) return {"no identity (an older result)"};
  CompareMaps(stored.value("files", Json()), current.value("files", Json()), "",
              &out);
  CompareMaps(stored.value("plugins", Json()), current.value("plugins", Json()),
              "plugin ", &out);
  CompareMaps(stored.value("modules", Json()), current.value("modules", Json()),
              "module ", &out);
  if (stored.value("ortholab", Json()) != current.value("ortholab", Json()))
    out.push_back("ortholab build changed");
  if (stored.value("mujoco", Json()) != current.value("mujoco", Json()))
    out.push_back("MuJoCo version changed");
  if (out.empty()) out.push_back("identity changed");
  return out;
}

void RerunReasons::Add(const std::vector<std::string>& reasons) {
  std::lock_guard<std::mutex> lock(mu_);
  ++count_;
  for (const auto& r : reasons) ++reasons_[r];
}

int64_t RerunReasons::count() const {
  std::lock_guard<std::mutex> lock(mu_);
  return count_;
}

std::string RerunReasons::Message() const {
  std::lock_guard<std::mutex> lock(mu_);
  if (count_ == 0) return "";
  std::vector<std::pair<int64_t, std::string>> ranked;
  for (const auto& [reason, n] : reasons_) ranked.push_back({-n, reason});
  std::sort(ranked.begin(), ranked.end());
  std::vector<std::string> names;
  for (const auto& r : ranked) names.push_back(r.second);
  return std::to_string(count_) + (count_ == 1 ? " variant" : " variants") +
         " rerun: " + NameList(names, kMaxReasons);
}

}  // namespace ortholab
