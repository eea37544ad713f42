// libortholab_python.so: Python controllers (python/ortholab/controller.py)
// as registry entries. The only binary that links libpython; the plugin
// loader dlopens it for a ".py" plugin (controllers/python_module.h).
//
// One interpreter per process: started here when the process has none (the
// ortholab executable), reused when it has one (a Python process that
// imported ortholab). The GIL is taken around every call into Python and
// released between them, so forked sweep workers each run their own copy
// of the interpreter with no contention. Per step, Compute passes cached
// numpy views onto the run's buffers (made once per buffer) through one
// vectorcall: no copy, no allocation but the dt float.
#include <dlfcn.h>
#include <ortholab/ortholab.h>
#include <pybind11/embed.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "controllers/python_module.h"

namespace py = pybind11;

namespace ortholab {
namespace {

// The GIL for the scope of one call into Python, whoever started the
// interpreter and whichever thread calls.
class Gil {
 public:
  Gil() : state_(PyGILState_Ensure()) {}
  ~Gil() { PyGILState_Release(state_); }
  Gil(const Gil&) = delete;
  Gil& operator=(const Gil&) = delete;

 private:
  PyGILState_STATE state_;
};

// `s` on one bounded line.
std::string OneLine(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  constexpr size_t kMaxBytes = 900;
  if (s.size() > kMaxBytes) s = s.substr(0, kMaxBytes) + "...";
  return s;
}

// A Python exception as "TypeName: message", one line, without traceback.
std::string PythonErrorText(const py::error_already_set& e) {
  std::string type = "Exception", message;
  try {
    type = py::str(e.type().attr("__name__"));
    message = py::str(e.value());
  } catch (...) {
  }
  return OneLine(message.empty() ? type : type + ": " + message);
}

// Starts the interpreter unless the process has one, then releases the
// GIL. The once-flag is the process's one piece of state: an interpreter
// is per process whatever we do.
void EnsureInterpreter() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (Py_IsInitialized()) return;
    // Extension modules (numpy's) take libpython's symbols from the global
    // scope; the loader opened this module, and libpython, RTLD_LOCAL.
    dlopen(ORTHOLAB_PYTHON_SONAME, RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD);
    // One BLAS thread: sweep workers are the parallelism, and a thread pool
    // started before fork() would be copied into every worker.
    setenv("OPENBLAS_NUM_THREADS", "1", 0);
    setenv("OMP_NUM_THREADS", "1", 0);
    py::initialize_interpreter(/*init_signal_handlers=*/false, 0, nullptr,
                               /*add_program_dir_to_path=*/false);
    // The package's __init__ then imports only the controller API: the
    // host is this executable, not the package's extension module.
    PySys_SetObject("_ortholab_host", Py_True);
    PyEval_SaveThread();
  });
}

// Folders that may hold the package (python/ortholab/controller.py in the
// source tree), from this module's place:
// the build tree (the source root's python/, named by the marker CMake
// writes beside the binaries) or an installed prefix (P/lib/python3...).
std::vector<std::string> PackageDirs() {
  namespace fs = std::filesystem;
  std::vector<std::string> dirs;
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&PackageDirs), &info) == 0 ||
      info.dli_fname == nullptr)
    return dirs;
  std::error_code ec;
  const fs::path here =
      fs::canonical(info.dli_fname, ec).parent_path().lexically_normal();
  std::vector<fs::path> candidates;
  std::ifstream marker(here / "ortholab-build-tree");
  std::string root;
  if (std::getline(marker, root) && !root.empty())
    candidates.push_back(fs::path(root) / "python");
  const std::string version =
      std::to_string(PY_MAJOR_VERSION) + "." + std::to_string(PY_MINOR_VERSION);
  for (const fs::path& lib : {here, here / ".." / "lib"}) {
    candidates.push_back(lib / "python3" / "dist-packages");
    candidates.push_back(lib / ("python" + version) / "site-packages");
    candidates.push_back(lib / ("python" + version) / "dist-packages");
  }
  for (const fs::path& c : candidates)
    if (fs::is_regular_file(c / "ortholab" / "controller.py", ec))
      dirs.push_back(c.lexically_normal().string());
  return dirs;
}

// ortholab.controller, putting the package's folder on sys.path when the
// interpreter does not find it by itself.
py::module_ ControllerModule() {
  try {
    return py::module_::import("ortholab.controller");
  } catch (const py::error_already_set& e) {
    if (!e.matches(PyExc_ImportError)) throw;
  }
  py::list path = py::module_::import("sys").attr("path");
  for (const std::string& dir : PackageDirs()) path.insert(0, dir);
  // A namespace package found before the folders were added is stale.
  py::module_::import("sys").attr("modules").attr("pop")("ortholab",
                                                         py::none());
  return py::module_::import("ortholab.controller");
}

Json ToJson(const py::handle& value) {
  return Json::parse(py::str(py::module_::import("json").attr("dumps")(value))
                         .cast<std::string>());
}

// One declared field, as the config archives visit it.
struct PyField {
  std::string name, kind;
  FieldMeta meta;
  Json default_value;
};

// A registered Python controller type. The Python objects are leaked on
// purpose: the registry outlives the interpreter's orderly life (it is a
// static destroyed at exit, without the GIL).
struct PyType {
  std::string type;
  std::vector<PyField> fields;
  PyObject* cls = nullptr;           // the Controller subclass
  PyObject* plant_class = nullptr;   // ortholab.controller.Plant
  PyObject* config_error = nullptr;  // ortholab.controller.ConfigError
};

// Visits every field with `a` (ConfigReader, ConfigWriter or
// ConfigDocumenter) through a typed copy of its value in `values`, so
// Python fields get a C++ field's checks, output and docs.
template <class Archive>
void VisitFields(Archive* a, const std::vector<PyField>& fields, Json* values) {
  for (const PyField& f : fields) {
    Json& v = (*values)[f.name];
    const char* n = f.name.c_str();
    if (f.kind == "number") {
      double x = v.get<double>();
      a->Visit(n, &x, f.meta);
      v = x;
    } else if (f.kind == "integer") {
      int x = v.get<int>();
      a->Visit(n, &x, f.meta);
      v = x;
    } else if (f.kind == "boolean") {
      bool x = v.get<bool>();
      a->Visit(n, &x, f.meta);
      v = x;
    } else if (f.kind == "string") {
      std::string x = v.get<std::string>();
      a->Visit(n, &x, f.meta);
      v = x;
    } else if (f.kind == "number list") {
      std::vector<double> x = v.get<std::vector<double>>();
      a->Visit(n, &x, f.meta);
      v = x;
    } else {
      std::vector<std::string> x = v.get<std::vector<std::string>>();
      a->Visit(n, &x, f.meta);
      v = x;
    }
  }
}

Json Defaults(const PyType& t) {
  Json values = Json::object();
  for (const PyField& f : t.fields) values[f.name] = f.default_value;
  return values;
}

// A numpy array viewing a C++ buffer, made once per buffer.
struct View {
  const double* data = nullptr;
  size_t size = 0;
  py::object array;
};

// A Python controller instance behind the Controller contract.
class PyController : public Controller {
 public:
  PyController(std::shared_ptr<const PyType> type, const Json& values,
               double period_s)
      : type_(std::move(type)), period_s_(period_s) {
    Gil gil;
    try {
      py::object config =
          py::module_::import("json").attr("loads")(values.dump());
      self_ = py::reinterpret_borrow<py::object>(type_->cls)
                  .attr("configure")(config, period_s);
      compute_ = self_.attr("compute");
      signals_ = self_.attr("signals");
      reference_size_ = self_.attr("reference_size").cast<int>();
      for (py::handle n : self_.attr("reference_names"))
        reference_names_.push_back(py::str(n));
      if (!reference_names_.empty())
        reference_size_ = static_cast<int>(reference_names_.size());
      for (py::handle s : self_.attr("signal_names"))
        signal_names_.push_back(py::str(s));
    } catch (const py::error_already_set& e) {
      Release();
      throw std::runtime_error(type_->type + ": " + PythonErrorText(e));
    }
  }
  ~PyController() override {
    Gil gil;
    Release();
  }

  void Reset(const PlantView& plant) override {
    Gil gil;
    views_.clear();
    nu_ = plant.model()->nu;
    // The plant is valid during reset only: a kept Plant's lookups of
    // missing names fall back to its own message afterwards.
    auto live = std::make_shared<const PlantView*>(&plant);
    std::vector<std::string> channels;
    for (int i = 0; i < plant.channel_count(); ++i)
      channels.push_back(plant.channel_name(i));
    const double timestep_s = plant.model()->opt.timestep;
    try {
      py::cpp_function missing([live](const std::string& name) {
        return *live ? (*live)->MissingChannelMessage(name)
                     : "no channel '" + name + "'";
      });
      py::object view = py::reinterpret_borrow<py::object>(type_->plant_class)(
          channels, plant.ActuatorNames(), nu_, timestep_s,
          period_s_ > 0 ? period_s_ : timestep_s, plant.mjcf_path(), missing);
      self_.attr("reset")(view);
      *live = nullptr;
    } catch (const py::error_already_set& e) {
      *live = nullptr;
      if (e.matches(type_->config_error)) {
        std::string field, message;
        try {
          field = py::str(e.value().attr("field"));
          message = py::str(e.value().attr("message"));
        } catch (...) {
        }
        throw InputError("", field, OneLine(message));
      }
      throw std::runtime_error(PythonErrorText(e) + " (in reset)");
    }
  }

  void Compute(const Observation& obs, const std::vector<double>& reference,
               double dt_s, double* ctrl) override {
    Gil gil;
    PyObject* args[4] = {
        ViewOf(obs.channels(), static_cast<size_t>(obs.channel_count()), false),
        ViewOf(reference.data(), reference.size(), false), nullptr,
        ViewOf(ctrl, static_cast<size_t>(nu_), true)};
    args[2] = PyFloat_FromDouble(dt_s);
    PyObject* result = PyObject_Vectorcall(compute_.ptr(), args, 4, nullptr);
    Py_XDECREF(args[2]);
    if (result == nullptr) {
      py::error_already_set e;
      throw std::runtime_error(PythonErrorText(e) + " (in compute)");
    }
    Py_DECREF(result);
  }

  int reference_size() const override { return reference_size_; }
  std::vector<std::string> reference_names() const override {
    return reference_names_;
  }
  std::vector<std::string> signal_names() const override {
    return signal_names_;
  }
  void Signals(double* out) const override {
    if (signal_names_.empty()) return;
    Gil gil;
    PyObject* view = ViewOf(out, signal_names_.size(), true);
    PyObject* result = PyObject_CallOneArg(signals_.ptr(), view);
    if (result == nullptr) {
      py::error_already_set e;
      throw std::runtime_error(PythonErrorText(e) + " (in signals)");
    }
    Py_DECREF(result);
  }

 private:
  // The view onto `data` (borrowed; cached). The run loop's buffers are
  // few and fixed (a sensor delay rotates through a ring of them), so
  // after the first steps no view is made.
  PyObject* ViewOf(const double* data, size_t size, bool writable) const {
    for (const View& v : views_)
      if (v.data == data && v.size == size) return v.array.ptr();
    constexpr size_t kMaxViews = 64;
    if (views_.size() >= kMaxViews) views_.clear();
    static const double kNone = 0.0;  // an empty buffer's stand-in address
    py::array_t<double> a({size}, {sizeof(double)},
                          data != nullptr ? data : &kNone, py::none());
    if (!writable) a.attr("setflags")(py::arg("write") = false);
    views_.push_back({data, size, std::move(a)});
    return views_.back().array.ptr();
  }
  void Release() {
    views_.clear();
    compute_ = py::object();
    signals_ = py::object();
    self_ = py::object();
  }

  std::shared_ptr<const PyType> type_;
  double period_s_;
  py::object self_, compute_, signals_;
  int reference_size_ = 1;
  std::vector<std::string> reference_names_;  // empty: positional
  int nu_ = 0;
  std::vector<std::string> signal_names_;
  mutable std::vector<View> views_;
};

class PyConfig : public ControllerConfig {
 public:
  PyConfig(std::shared_ptr<const PyType> type, Json values)
      : type_(std::move(type)), values_(std::move(values)) {}
  Json ToJson() const override { return values_; }
  std::unique_ptr<Controller> Make(
      const ControllerContext& context) const override {
    return std::make_unique<PyController>(type_, values_, context.period_s);
  }

 private:
  std::shared_ptr<const PyType> type_;
  Json values_;
};

// A field as Field.describe() wrote it; a bad declaration names the type
// and field.
PyField ReadField(const std::string& type, const py::dict& d) {
  PyField f;
  f.name = py::str(d["name"]);
  f.kind = py::str(d["kind"]);
  f.default_value = ToJson(d["default"]);
  f.meta.unit = py::str(d["unit"]);
  f.meta.doc = py::str(d["doc"]);
  f.meta.range.min = d["min"].cast<double>();
  f.meta.range.max = d["max"].cast<double>();
  f.meta.range.min_exclusive = d["min_exclusive"].cast<bool>();
  f.meta.choices = d["choices"].cast<std::vector<std::string>>();
  const Json& v = f.default_value;
  const bool ok = f.kind == "number"        ? v.is_number()
                  : f.kind == "integer"     ? v.is_number_integer()
                  : f.kind == "boolean"     ? v.is_boolean()
                  : f.kind == "string"      ? v.is_string()
                  : f.kind == "number list" ? v.is_array()
                                            : v.is_array();
  if (!ok)
    throw std::runtime_error(type + "." + f.name + ": default " + v.dump() +
                             " is not a " + f.kind);
  return f;
}

ControllerEntry MakeEntry(const py::dict& d, const py::module_& module) {
  auto t = std::make_shared<PyType>();
  t->type = py::str(d["type"]);
  for (py::handle field : d["fields"])
    t->fields.push_back(
        ReadField(t->type, py::reinterpret_borrow<py::dict>(field)));
  t->cls = py::object(d["class"]).release().ptr();
  t->plant_class = py::object(module.attr("Plant")).release().ptr();
  t->config_error = py::object(module.attr("ConfigError")).release().ptr();

  ControllerEntry e;
  e.type = t->type;
  e.summary = py::str(d["summary"]);
  std::shared_ptr<const PyType> type = t;
  e.read = [type](JsonReader& r) -> std::shared_ptr<const ControllerConfig> {
    Json values = Defaults(*type);
    ConfigReader archive(r);
    VisitFields(&archive, type->fields, &values);
    r.Finish();
    return std::make_shared<PyConfig>(type, std::move(values));
  };
  ConfigDocumenter documenter;
  Json defaults = Defaults(*t);
  VisitFields(&documenter, t->fields, &defaults);
  e.fields = documenter.fields();
  e.example_mjcf = py::str(d["example_mjcf"]);
  e.example_config = ToJson(d["example_config"]);
  return e;
}

void Register(const char* path, ControllerRegistrar* registrar,
              OrtholabPythonLoad* load) {
  EnsureInterpreter();
  // A host interpreter of another minor version has another ABI.
  const std::string built = std::to_string(PY_MAJOR_VERSION) + "." +
                            std::to_string(PY_MINOR_VERSION) + ".";
  const std::string running = Py_GetVersion();
  if (running.rfind(built, 0) != 0)
    throw std::runtime_error(
        "this process runs Python " + running.substr(0, running.find(' ')) +
        ", " + ORTHOLAB_PYTHON_SONAME " was built for " + built + "x");
  Gil gil;
  try {
    py::module_ module = ControllerModule();
    // numpy now, in the process the sweep workers are forked from, rather
    // than once in every worker at its first step.
    py::array_t<double> warm(1);
    py::tuple loaded = module.attr("load_plugin")(path);
    for (py::handle d : loaded[0])
      registrar->Add(MakeEntry(py::reinterpret_borrow<py::dict>(d), module));
    for (py::handle s : loaded[1]) load->sources.push_back(py::str(s));
    load->runtime =
        std::string(py::str(
            py::module_::import("platform").attr("python_implementation")())) +
        " " +
        std::string(
            py::str(py::module_::import("platform").attr("python_version")()));
  } catch (const py::error_already_set& e) {
    throw std::runtime_error(PythonErrorText(e));
  }
}

}  // namespace
}  // namespace ortholab

// The handshake record (ortholab/plugin.h) the loader checks before it
// calls the entry below.
extern "C" __attribute__((visibility("default"))) const OrtholabPluginInfo*
ortholab_plugin_info() {
  static const OrtholabPluginInfo info = ortholab::ThisBuildPluginInfo();
  return &info;
}

extern "C" __attribute__((visibility("default"))) void
ortholab_python_register_v1(const char* path,
                            ortholab::ControllerRegistrar* registrar,
                            OrtholabPythonLoad* load) {
  ortholab::Register(path, registrar, load);
}
