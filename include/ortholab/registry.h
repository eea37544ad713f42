// Builds controllers from their JSON spec by `type`, in the manner of
// mujoco_mpc's task registry. The built-in controllers are registered at
// start-up; plugins (ortholab/plugin.h) add theirs when loaded, before any
// run starts. Entries are never removed or changed once added.
#pragma once

#include <ortholab/config.h>
#include <ortholab/controller.h>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ortholab {

struct ControllerEntry {
  std::string type;
  std::string summary;
  // Reads the parameters (all but "type" and "period_s"); must call
  // r.Finish() so unknown keys are errors.
  std::function<std::unique_ptr<Controller>(JsonReader& r)> make;
  // Every field with its default, unit, range and doc.
  std::vector<FieldDoc> fields;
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
  e.make = [](JsonReader& r) -> std::unique_ptr<Controller> {
    Config c = ReadConfig<Config>(r);
    r.Finish();
    return std::make_unique<C>(c);
  };
  e.fields = DescribeConfig<Config>();
  e.example_mjcf = std::move(example_mjcf);
  e.example_config = std::move(example_config);
  return e;
}

// A controller whose resolved config is its Config struct written back.
template <class ConfigT>
class ConfiguredController : public Controller {
 public:
  explicit ConfiguredController(const ConfigT& config) : config_(config) {}
  Json Config() const override { return WriteConfig(config_); }
  const ConfigT& config() const { return config_; }

 protected:
  ConfigT config_;
};

// Every registered controller (built-in ones first, then plugins' in load
// order). A snapshot: safe to use while another thread loads a plugin.
std::vector<ControllerEntry> ControllerRegistry();

// The registered types, in registry order.
std::vector<std::string> ControllerTypes();

// The entry of `type`, or nullptr. Entries are never changed or removed, so
// the pointer stays valid for the life of the process.
const ControllerEntry* FindController(const std::string& type);

struct ControllerSpec {
  std::string type;
  std::optional<double> period_s;  // unset: every simulation step
  Json config;                     // resolved parameters, without type/period

  // A field of a spec (ortholab/config.h): read with ParseControllerSpec,
  // written with ControllerSpecToJson.
  void ReadJson(const Json& value, const std::string& file,
                const std::string& path);
  Json ToJson() const;
};

// Parses and validates `controller` (throws InputError naming file and path).
ControllerSpec ParseControllerSpec(const Json& value, const std::string& file,
                                   const std::string& path);
Json ControllerSpecToJson(const ControllerSpec& spec);

// A fresh controller from a resolved spec.
std::unique_ptr<Controller> MakeController(const ControllerSpec& spec,
                                           const std::string& file,
                                           const std::string& path);

}  // namespace ortholab
