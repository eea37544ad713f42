// `ortholab inspect MODEL.xml [--controller TYPE] [--config JSON] [--json]`:
// what a model offers a controller and what a controller lacks in it.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/commands.h"
#include "controllers/registry.h"
#include "core/error.h"
#include "core/files.h"
#include "core/text.h"
#include "experiment/inspect.h"
#include "experiment/spec.h"
#include "plant/plant.h"

namespace ortholab {
namespace {

using OrderedJson = nlohmann::ordered_json;

std::string RangeText(const std::optional<std::vector<double>>& r) {
  if (!r) return "unlimited";
  return "[" + FormatNumber((*r)[0], kMessageDigits) + ", " +
         FormatNumber((*r)[1], kMessageDigits) + "]";
}

std::string GearText(const std::vector<double>& gear) {
  std::string s;
  for (double g : gear)
    s += (s.empty() ? "" : " ") + FormatNumber(g, kMessageDigits);
  return s;
}

void PrintColumns(const std::vector<std::vector<std::string>>& rows) {
  std::fputs(FormatColumns(rows, "  ").c_str(), stdout);
}

void PrintModel(const std::string& path, const ModelInfo& info) {
  std::printf("model: %s\ntimestep: %s s, integrator: %s\n", path.c_str(),
              FormatNumber(info.timestep_s, kMessageDigits).c_str(),
              info.integrator.c_str());
  std::printf("\njoints (%zu)\n", info.joints.size());
  std::vector<std::vector<std::string>> rows = {{"name", "type", "range"}};
  std::string scalar;
  for (const auto& j : info.joints) {
    std::string unit = j.type == "slide" ? " m" : j.range ? " rad" : "";
    rows.push_back(
        {j.name, j.type, RangeText(j.range) + (j.range ? unit : "")});
    if (j.type == "hinge" || j.type == "slide")
      scalar += (scalar.empty() ? "" : ", ") + j.name;
  }
  if (!info.joints.empty()) PrintColumns(rows);
  std::printf("\nactuators (%zu)\n", info.actuators.size());
  rows = {{"name", "kind", "target", "gear", "ctrlrange", "forcerange"}};
  for (const auto& a : info.actuators) {
    rows.push_back({a.name, a.kind, a.target_type + " " + a.target,
                    GearText(a.gear), RangeText(a.ctrlrange),
                    RangeText(a.forcerange)});
  }
  if (!info.actuators.empty()) PrintColumns(rows);
  std::printf("\nsensors (%zu)\n", info.sensors.size());
  rows = {{"name", "type", "object", "dim"}};
  for (const auto& s : info.sensors) {
    rows.push_back(
        {s.name, s.type,
         s.object_type.empty() ? "-" : s.object_type + " " + s.object,
         std::to_string(s.dim)});
  }
  if (!info.sensors.empty()) PrintColumns(rows);
  if (!scalar.empty()) {
    std::printf(
        "\nchannels without a sensor: qpos.J and qvel.J for the joints %s\n",
        scalar.c_str());
  }
}

// The starting spec of `spec` on the model, written to o.write_spec: the
// model named from the spec's folder; checked by parsing it back.
void WriteStartingSpec(const InspectOptions& o, const ControllerSpec& spec,
                       const mjModel* model) {
  namespace fs = std::filesystem;
  const fs::path out = fs::absolute(o.write_spec);
  const fs::path mjcf = fs::absolute(o.model).lexically_normal();
  const fs::path rel = mjcf.lexically_relative(out.parent_path());
  const std::string name = fs::path(o.model).stem().string() + "_" + spec.type;
  const Json doc = StartingSpec(
      spec, model, rel.empty() ? mjcf.string() : rel.string(), name);
  const std::string text = doc.dump(2) + "\n";
  // Its folder first: the model is found from there.
  std::error_code ec;
  fs::create_directories(out.parent_path(), ec);
  ParseExperimentText(text, out.string());  // what is written runs
  WriteFileAtomic(out.string(), text);
}

}  // namespace

int CommandInspect(const InspectOptions& o) {
  ModelPtr model = LoadModel(o.model);
  const ModelInfo info = DescribeModel(model.get());
  const bool with_controller = !o.controller.empty() || !o.config.empty();
  ControllerSpec spec;
  std::vector<ModelProblem> problems;
  std::vector<std::string> notes;
  if (with_controller) {
    spec = InspectControllerSpec(o.controller, o.config, model.get(), &notes);
    problems = CheckControllerFit(spec, model.get(), o.model);
  }
  if (!o.write_spec.empty()) {
    if (!with_controller)
      throw InputError("--write-spec", "", "needs --controller TYPE");
    if (problems.empty()) WriteStartingSpec(o, spec, model.get());
  }
  if (o.json) {
    std::printf("%s\n",
                InspectJson(o.model, info, with_controller ? &spec : nullptr,
                            notes, problems)
                    .dump(2)
                    .c_str());
  } else {
    PrintModel(o.model, info);
    if (with_controller) {
      std::printf("\ncontroller %s", spec.type.c_str());
      const std::vector<std::string> needs = ControllerNeeds(spec.type);
      if (!notes.empty()) {
        // The full config is in --json; here what was chosen.
        std::printf(" (config guessed from the model; --config sets one)\n");
        for (const auto& n : notes) std::printf("  note: %s\n", n.c_str());
        std::printf("controller %s", spec.type.c_str());
      }
      if (problems.empty()) {
        std::printf(": fits (every name binds)\n");
      } else {
        std::printf(": %zu problem%s\n", problems.size(),
                    problems.size() == 1 ? "" : "s");
        for (const auto& p : problems) {
          std::printf("  %s: %s\n    fix: %s\n", p.field.c_str(),
                      p.problem.c_str(), p.fix.c_str());
        }
      }
      if (!needs.empty()) {
        std::printf("  (%s needs:", spec.type.c_str());
        for (size_t i = 0; i < needs.size(); ++i)
          std::printf("%s %s", i == 0 ? "" : ";", needs[i].c_str());
        std::printf(")\n");
      }
    }
  }
  if (!o.write_spec.empty() && !o.json) {
    if (problems.empty()) {
      std::printf("\nstarting spec written to %s (ortholab run %s)\n",
                  o.write_spec.c_str(), o.write_spec.c_str());
    } else {
      std::printf("\nno starting spec written: fix the problems first\n");
    }
  }
  return problems.empty() ? kExitOk : kExitCheckFailed;
}

}  // namespace ortholab
