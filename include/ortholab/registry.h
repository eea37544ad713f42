// Builds controllers from their JSON spec by `type`, in the manner of
// mujoco_mpc's task registry. The built-in controllers are registered at
// start-up; plugins (ortholab/plugin.h) add theirs when loaded, before any
// run starts. Entries are never removed or changed once added.
#pragma once

#include <ortholab/config.h>
#include <ortholab/controller.h>
#include <ortholab/export.h>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace ortholab {

// What a controller is made with besides its parameters.
struct ControllerContext {
  // The period Compute is called with (s): controller.period_s rounded to
  // whole timesteps, or the timestep. Given at construction, so no setter
  // on the plant carries it.
  double period_s = 0.0;
};

// A controller's parameters as read: its Config struct behind a
// type-erased handle, built by its registry entry. Immutable: a spec's
// copies share it.
class ControllerConfig {
 public:
  virtual ~ControllerConfig() = default;
  // Every field (defaults too), without "type" and "period_s".
  virtual Json ToJson() const = 0;
  // A fresh controller with these parameters.
  virtual std::unique_ptr<Controller> Make(
      const ControllerContext& context) const = 0;
  // The resolve step (after reading, before any run): the config with its
  // files resolved against the spec `file` (a controller's own `model`),
  // or itself when it has none. InputError under `path`, the controller's
  // spec path.
  virtual std::shared_ptr<const ControllerConfig> Resolve(
      const std::string& /*file*/, const std::string& /*path*/) const {
    return nullptr;
  }
  // Whether PeriodProblem has anything to check (then the resolve step
  // finds the timestep, loading the model when the spec does not set it).
  virtual bool ChecksPeriod() const { return false; }
  // What is wrong with running at `period_s` on a model stepping
  // `timestep_s` ("" if nothing). The resolve step names the field: the
  // spec's controller.period_s, or timestep when that is unset.
  virtual std::string PeriodProblem(double /*period_s*/,
                                    double /*timestep_s*/) const {
    return "";
  }
};

namespace internal {
template <class T, class = void>
struct HasResolve : std::false_type {};
template <class T>
struct HasResolve<T, decltype(std::declval<T&>().Resolve(std::string(),
                                                         std::string()),
                              void())> : std::true_type {};
template <class T, class = void>
struct HasPeriodProblem : std::false_type {};
template <class T>
struct HasPeriodProblem<
    T, decltype(std::declval<const T&>().PeriodProblem(0.0, 0.0), void())>
    : std::true_type {};
}  // namespace internal

// The ControllerConfig of controller `C` made from `Config`: C is built
// with (config, context) when it takes both, else with (config).
template <class C, class Config>
class TypedControllerConfig : public ControllerConfig {
 public:
  explicit TypedControllerConfig(Config value) : value_(std::move(value)) {}
  const Config& value() const { return value_; }
  Json ToJson() const override { return WriteConfig(value_); }
  std::unique_ptr<Controller> Make(
      const ControllerContext& context) const override {
    if constexpr (std::is_constructible_v<C, const Config&,
                                          const ControllerContext&>) {
      return std::make_unique<C>(value_, context);
    } else {
      (void)context;
      return std::make_unique<C>(value_);
    }
  }
  std::shared_ptr<const ControllerConfig> Resolve(
      const std::string& file, const std::string& path) const override {
    if constexpr (internal::HasResolve<Config>::value) {
      auto resolved = std::make_shared<TypedControllerConfig>(value_);
      resolved->value_.Resolve(file, path);
      return resolved;
    } else {
      (void)file;
      (void)path;
      return nullptr;
    }
  }
  bool ChecksPeriod() const override {
    return internal::HasPeriodProblem<Config>::value;
  }
  std::string PeriodProblem(double period_s, double timestep_s) const override {
    if constexpr (internal::HasPeriodProblem<Config>::value) {
      return value_.PeriodProblem(period_s, timestep_s);
    } else {
      (void)period_s;
      (void)timestep_s;
      return "";
    }
  }

 private:
  Config value_;
};

struct ControllerEntry {
  std::string type;
  std::string summary;
  // Reads the parameters (all but "type" and "period_s") into the typed
  // config; must call r.Finish() so unknown keys are errors.
  std::function<std::shared_ptr<const ControllerConfig>(JsonReader& r)> read;
  // Every field with its default, unit, range and doc.
  std::vector<FieldDoc> fields;
  // The JSON Schema of the parameters (ConfigJsonSchema; null: any).
  Json schema;
  // A small model and spec it runs on: the contract test (and
  // `ortholab controllers TYPE --check`) runs every controller on its
  // example.
  std::string example_mjcf;
  Json example_config;
  // "built-in", or the plugin file it came from (set by the registry).
  std::string source;
};

// The entry of a controller `C` constructed from a config struct `Config`
// (ortholab/config.h): reading, checks and docs all come from
// Config::Serialize. `C` usually derives from ConfiguredController<Config>.
template <class C, class Config>
ControllerEntry MakeControllerEntry(std::string type, std::string summary,
                                    std::string example_mjcf,
                                    Json example_config) {
  ControllerEntry e;
  e.type = std::move(type);
  e.summary = std::move(summary);
  e.read = [](JsonReader& r) -> std::shared_ptr<const ControllerConfig> {
    Config c = ReadConfig<Config>(r);
    r.Finish();
    return std::make_shared<TypedControllerConfig<C, Config>>(std::move(c));
  };
  e.fields = DescribeConfig<Config>();
  e.schema = ConfigJsonSchema<Config>();
  e.example_mjcf = std::move(example_mjcf);
  e.example_config = std::move(example_config);
  return e;
}

// A controller that keeps its Config struct.
template <class ConfigT>
class ConfiguredController : public Controller {
 public:
  explicit ConfiguredController(const ConfigT& config) : config_(config) {}
  const ConfigT& config() const { return config_; }

 protected:
  ConfigT config_;
};

// Every registered controller (built-in ones first, then plugins' in load
// order). A snapshot: safe to use while another thread loads a plugin.
ORTHOLAB_API std::vector<ControllerEntry> ControllerRegistry();

// The registered types, in registry order.
ORTHOLAB_API std::vector<std::string> ControllerTypes();

// The entry of `type`, or nullptr. Entries are never changed or removed, so
// the pointer stays valid for the life of the process.
ORTHOLAB_API const ControllerEntry* FindController(const std::string& type);

struct ControllerSpec {
  std::string type;
  std::optional<double> period_s;  // unset: every simulation step
  // The typed parameters (without type/period_s), built by the entry.
  std::shared_ptr<const ControllerConfig> config;

  // The parameters as JSON (config->ToJson(); {} when unset).
  Json ConfigJson() const;
  // A field of a spec (ortholab/config.h): read with ParseControllerSpec,
  // written with ControllerSpecToJson.
  void ReadJson(const Json& value, const std::string& file,
                const std::string& path);
  Json ToJson() const;
  // Its schema: a reference to the spec schema's "$defs"/"controller"
  // (ControllerJsonSchema in src/controllers/registry.h), since a
  // controller may hold another.
  static Json JsonSchema() { return Json{{"$ref", "#/$defs/controller"}}; }
};

// Parses and validates `controller` (throws InputError naming file and path).
ORTHOLAB_API ControllerSpec ParseControllerSpec(const Json& value,
                                                const std::string& file,
                                                const std::string& path);
ORTHOLAB_API Json ControllerSpecToJson(const ControllerSpec& spec);

// A fresh controller from a spec's typed config (no JSON is read).
// InputError paths it throws are put under `path`.
ORTHOLAB_API std::unique_ptr<Controller> MakeController(
    const ControllerSpec& spec, const ControllerContext& context,
    const std::string& file, const std::string& path);

}  // namespace ortholab
