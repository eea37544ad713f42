#include "controllers/registry.h"

#include <dlfcn.h>
#include <fcntl.h>
#include <ortholab/plugin.h>
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <deque>
#include <filesystem>
#include <mutex>
#include <stdexcept>

#include "controllers/admittance.h"
#include "controllers/impedance.h"
#include "controllers/mpc.h"
#include "controllers/pid3.h"
#include "controllers/plugin_handshake.h"
#include "controllers/plugins.h"
#include "controllers/python_module.h"
#include "core/error.h"
#include "core/text.h"
#include "qp/alglib_qp.h"

namespace ortholab {
namespace {

// The process's registry: built-in entries, then plugins' in load order.
// Append-only under a mutex; entries live in a deque so a reference stays
// valid while another plugin is added.
class Registry {
 public:
  static Registry& Get() {
    static Registry registry;
    return registry;
  }

  std::vector<ControllerEntry> Snapshot() {
    std::lock_guard<std::mutex> lock(mutex_);
    return {entries_.begin(), entries_.end()};
  }

  const ControllerEntry* Find(const std::string& type) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& e : entries_) {
      if (e.type == type) return &e;
    }
    return nullptr;
  }

  std::vector<std::string> Types() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::string> types;
    for (const auto& e : entries_) types.push_back(e.type);
    return types;
  }

  std::vector<std::string> Plugins() {
    std::lock_guard<std::mutex> lock(mutex_);
    return plugins_;
  }

  std::optional<PythonPluginInfo> Python(const std::string& canonical) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& p : python_)
      if (p.path == canonical) return p;
    return std::nullopt;
  }

  void Load(const std::string& path);

 private:
  Registry() {
    for (ControllerEntry e :
         {ImpedanceController::Entry(), AdaptiveImpedanceController::Entry(),
          Pid3Controller::Entry(), AdmittanceController::Entry(),
          MpcController::Entry()}) {
      e.source = "built-in";
      entries_.push_back(std::move(e));
    }
  }

  std::mutex mutex_;
  std::deque<ControllerEntry> entries_;
  std::vector<std::string> plugins_;
  std::vector<PythonPluginInfo> python_;
};

// Puts the working directory back when it goes out of scope: a plugin that
// changes it while loading (a static initialiser, its registration) does
// not move where the command's relative paths lead.
class WorkingDirectoryGuard {
 public:
  WorkingDirectoryGuard()
      : fd_(open(".", O_RDONLY | O_DIRECTORY | O_CLOEXEC)) {}
  WorkingDirectoryGuard(const WorkingDirectoryGuard&) = delete;
  WorkingDirectoryGuard& operator=(const WorkingDirectoryGuard&) = delete;
  ~WorkingDirectoryGuard() {
    if (fd_ < 0) return;
    const int rc = fchdir(fd_);
    (void)rc;  // nothing better to do: the folder is gone or unreadable
    close(fd_);
  }

 private:
  int fd_;
};

// Collects a plugin's entries; they are added only if all are valid.
class CollectingRegistrar : public ControllerRegistrar {
 public:
  void Add(ControllerEntry entry) override {
    entries.push_back(std::move(entry));
  }
  std::vector<ControllerEntry> entries;
};

// Refuses a plugin whose handshake record (ortholab/plugin.h) differs from
// this library's, naming every difference; its registration is never run.
void CheckHandshake(const std::string& path, void* handle) {
  using InfoFn = const OrtholabPluginInfo* (*)();
  auto info_fn =
      reinterpret_cast<InfoFn>(dlsym(handle, "ortholab_plugin_info"));
  const std::string rebuild = ": rebuild the plugin against this ortholab";
  if (info_fn == nullptr) {
    // Plugins of ortholab 0.2.0 and before: a bare ABI version.
    auto abi = reinterpret_cast<int (*)()>(
        dlsym(handle, "ortholab_plugin_abi_version"));
    if (abi == nullptr) {
      throw InputError(path, "",
                       "not an ortholab plugin (no ortholab_plugin_info: "
                       "define it with ORTHOLAB_PLUGIN from "
                       "<ortholab/plugin.h>)");
    }
    throw InputError(
        path, "",
        "plugin ABI version " + std::to_string(abi()) +
            " without a handshake, this ortholab (" ORTHOLAB_VERSION
            ") expects " +
            std::to_string(ORTHOLAB_PLUGIN_ABI_VERSION) + rebuild);
  }
  const OrtholabPluginInfo* info = info_fn();
  if (info == nullptr || info->magic != kOrtholabPluginMagic ||
      info->info_size < offsetof(OrtholabPluginInfo, abi_version) +
                            sizeof(info->abi_version)) {
    throw InputError(
        path, "",
        "ortholab_plugin_info returned no handshake record" + rebuild);
  }
  const std::string differences =
      PluginHandshakeDifferences(*info, ThisBuildPluginInfo());
  if (!differences.empty()) {
    throw InputError(path, "", "refused: " + differences + rebuild);
  }
}

bool IsPythonPlugin(const std::string& path) {
  return path.size() > 3 && path.compare(path.size() - 3, 3, ".py") == 0;
}

// The Python controller module (controllers/python_module.h), looked for as
// the ALGLIB module is; `module_path` is the file the loader opened.
void* LoadPythonModule(const std::string& plugin, std::string* module_path) {
  std::string why;
  for (const std::string& candidate :
       ModulePathsBesideThisBinary(ORTHOLAB_PYTHON_MODULE)) {
    void* handle = dlopen(candidate.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      const char* e = dlerror();
      why += (why.empty() ? "" : "; ") +
             (e ? std::string(e) : candidate + ": not found");
      continue;
    }
    Dl_info info{};
    void* sym = dlsym(handle, "ortholab_plugin_info");
    *module_path = sym != nullptr && dladdr(sym, &info) != 0 && info.dli_fname
                       ? info.dli_fname
                       : candidate;
    return handle;
  }
  throw InputError(plugin, "",
                   "a Python controller needs " ORTHOLAB_PYTHON_MODULE
                   ", and none could be loaded (" +
                       ShortForMessage(why, kForeignMessageBytes) +
                       "): build ortholab with python3-dev and pybind11-dev "
                       "installed (target ortholab_python)");
}

void Registry::Load(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw InputError(path, "", "no such plugin file");
  }
  const std::string canonical = fs::canonical(path, ec).string();
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& p : plugins_) {
    if (p == canonical) return;
  }
  const WorkingDirectoryGuard working_directory;
  const bool python = IsPythonPlugin(canonical);
  // RTLD_LOCAL: a plugin's own symbols do not leak into the next one's.
  // The handle is never closed: the registry holds its functions.
  std::string module_path;
  void* handle = python ? LoadPythonModule(path, &module_path)
                        : dlopen(canonical.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* why = dlerror();
    throw InputError(path, "",
                     std::string("cannot load the plugin: ") +
                         (why ? why : "unknown dlopen error"));
  }
  CheckHandshake(python ? module_path : path, handle);
  std::function<void(ControllerRegistrar*)> reg;
  PythonPluginInfo python_info{canonical, {}, "", module_path};
  if (python) {
    auto entry = reinterpret_cast<OrtholabPythonRegister>(
        dlsym(handle, ORTHOLAB_PYTHON_ENTRY));
    if (entry == nullptr) {
      throw InputError(path, "",
                       module_path + " has no " ORTHOLAB_PYTHON_ENTRY
                                     " (a module of another ortholab)");
    }
    reg = [&](ControllerRegistrar* r) {
      OrtholabPythonLoad load;
      entry(canonical.c_str(), r, &load);
      python_info.sources = std::move(load.sources);
      python_info.runtime = std::move(load.runtime);
    };
  } else {
    auto native = reinterpret_cast<void (*)(ControllerRegistrar*)>(
        dlsym(handle, "ortholab_plugin_register"));
    if (native == nullptr) {
      throw InputError(
          path, "",
          "not an ortholab plugin (no ortholab_plugin_register: "
          "define it with ORTHOLAB_PLUGIN from <ortholab/plugin.h>)");
    }
    reg = native;
  }
  CollectingRegistrar collected;
  try {
    reg(&collected);
  } catch (const std::exception& e) {
    throw InputError(path, "",
                     "the plugin failed to register: " +
                         ShortForMessage(e.what(), kForeignMessageBytes));
  } catch (...) {
    throw InputError(path, "",
                     "the plugin failed to register (a non-standard "
                     "exception)");
  }
  if (collected.entries.empty()) {
    throw InputError(path, "", "the plugin registers no controller");
  }
  for (size_t i = 0; i < collected.entries.size(); ++i) {
    const ControllerEntry& e = collected.entries[i];
    if (e.type.empty() || !e.read) {
      throw InputError(
          path, "",
          "controller " + std::to_string(i) + " has no type or no factory");
    }
    for (const auto& known : entries_) {
      if (known.type == e.type) {
        throw InputError(path, "",
                         "controller type '" + e.type +
                             "' is already registered by " + known.source);
      }
    }
    for (size_t j = 0; j < i; ++j) {
      if (collected.entries[j].type == e.type) {
        throw InputError(path, "",
                         "controller type '" + e.type +
                             "' is registered twice by this plugin");
      }
    }
  }
  for (auto& e : collected.entries) {
    e.source = canonical;
    entries_.push_back(std::move(e));
  }
  plugins_.push_back(canonical);
  if (python) python_.push_back(std::move(python_info));
}

std::shared_ptr<const ControllerConfig> Read(const ControllerEntry& entry,
                                             const Json& params,
                                             const std::string& file,
                                             const std::string& path) {
  JsonReader r(params, file, path);
  // The registry owns these two keys; mark them read for Finish().
  r.Optional("type");
  r.Optional("period_s");
  try {
    return entry.read(r);
  } catch (const InputError& e) {
    // A plugin's reader may throw a path of its own config: put it under
    // the spec's.
    if (e.path() == path || e.path().rfind(path + ".", 0) == 0) throw;
    throw InputError(e.file().empty() ? file : e.file(),
                     NestErrorPath(path, e.path()), e.message());
  }
}

}  // namespace

std::vector<ControllerEntry> ControllerRegistry() {
  return Registry::Get().Snapshot();
}

std::vector<std::string> ControllerTypes() { return Registry::Get().Types(); }

const ControllerEntry* FindController(const std::string& type) {
  return Registry::Get().Find(type);
}

void LoadPlugin(const std::string& path) { Registry::Get().Load(path); }

std::vector<std::string> LoadedPlugins() { return Registry::Get().Plugins(); }

std::optional<PythonPluginInfo> FindPythonPlugin(const std::string& canonical) {
  return Registry::Get().Python(canonical);
}

ControllerSpec ParseControllerSpec(const Json& value, const std::string& file,
                                   const std::string& path) {
  JsonReader r(value, file, path);
  ControllerSpec spec;
  spec.type = r.Choice("type", "", ControllerTypes());
  spec.period_s = r.OptionalNumber("period_s", Range::Positive());
  spec.config = Read(*FindController(spec.type), value, file, path);
  return spec;
}

void ControllerSpec::ReadJson(const Json& value, const std::string& file,
                              const std::string& path) {
  *this = ParseControllerSpec(value, file, path);
}

Json ControllerSpec::ToJson() const { return ControllerSpecToJson(*this); }

Json ControllerSpec::ConfigJson() const {
  return config ? config->ToJson() : Json::object();
}

void ResolveControllerSpec(ControllerSpec& spec, const std::string& file,
                           const std::string& path,
                           const std::function<double()>& timestep_s) {
  if (!spec.config) return;
  if (auto resolved = spec.config->Resolve(file, path)) spec.config = resolved;
  if (!timestep_s || !spec.config->ChecksPeriod()) return;
  const double step_s = timestep_s();
  const std::string problem =
      spec.config->PeriodProblem(spec.period_s.value_or(step_s), step_s);
  if (problem.empty()) return;
  // Running every timestep, the timestep is what to change.
  const double period_s = spec.period_s.value_or(step_s);
  const bool every_step = std::fabs(period_s - step_s) <= 1e-9 * step_s;
  throw InputError(file, every_step ? "timestep" : JoinPath(path, "period_s"),
                   problem);
}

Json ControllerJsonSchema() {
  Json types = Json::array(), cases = Json::array();
  for (const ControllerEntry& e : ControllerRegistry()) {
    types.push_back(e.type);
    Json then = e.schema.is_object()
                    ? e.schema
                    : Json{{"type", "object"}, {"properties", Json::object()}};
    then["properties"]["type"] = {{"const", e.type}};
    then["properties"]["period_s"] = {
        {"type", {"number", "null"}},
        {"exclusiveMinimum", 0},
        {"x-unit", "s"},
        {"description", "control period (null: every simulation step)"}};
    if (!e.summary.empty()) then["description"] = e.summary;
    cases.push_back({{"if",
                      {{"properties", {{"type", {{"const", e.type}}}}},
                       {"required", {"type"}}}},
                     {"then", then}});
  }
  return Json{{"type", "object"},
              {"required", {"type"}},
              {"properties", {{"type", {{"enum", types}}}}},
              {"allOf", cases}};
}

Json ControllerSpecToJson(const ControllerSpec& spec) {
  Json j = spec.ConfigJson();
  j["type"] = spec.type;
  j["period_s"] = spec.period_s ? Json(*spec.period_s) : Json(nullptr);
  return j;
}

std::unique_ptr<Controller> MakeController(const ControllerSpec& spec,
                                           const ControllerContext& context,
                                           const std::string& file,
                                           const std::string& path) {
  if (!spec.config) {
    throw InputError(
        file, JoinPath(path, "type"),
        "no controller was read (type " + QuoteForMessage(spec.type) + ")");
  }
  try {
    return spec.config->Make(context);
  } catch (const InputError& e) {
    throw InputError(e.file().empty() ? file : e.file(),
                     NestErrorPath(path, e.path()), e.message());
  }
}

std::string NestErrorPath(const std::string& base, const std::string& path) {
  if (path.empty()) return base;
  return JoinPath(base, path);
}

void ResetController(Controller& c, const PlantView& plant,
                     const std::string& file, const std::string& base) {
  try {
    c.Reset(plant);
  } catch (const InputError& e) {
    // Paths a controller throws are relative to its own config.
    throw InputError(file.empty() ? e.file() : file,
                     NestErrorPath(base, e.path()), e.message());
  } catch (const std::exception& e) {
    // Not bad input: rethrown as it is unless its text needs bounding to
    // one line (an InputError's parts are bounded when it is made).
    std::string what = ShortForMessage(e.what(), kForeignMessageBytes);
    if (what == e.what()) throw;
    throw std::runtime_error(std::move(what));
  }
}

}  // namespace ortholab
