#include "controllers/binding.h"

#include "core/error.h"
#include "core/paths.h"

namespace ortholab {

int BindChannel(const Plant& plant, const std::string& name,
                const std::string& field) {
  int adr = plant.FindChannel(name);
  if (adr < 0) {
    std::string known;
    for (const auto& c : plant.channels())
      known += (known.empty() ? "" : ", ") + c.name;
    throw InputError("", "controller." + field,
                     "the model has no sensor channel '" + name +
                         "' (channels: " + known + ")");
  }
  return adr;
}

std::vector<int> BindActuators(const Plant& plant,
                               const std::vector<std::string>& names,
                               const std::string& field) {
  if (names.empty()) {
    throw InputError("", "controller." + field,
                     "expected at least one actuator");
  }
  std::vector<int> ids;
  for (size_t i = 0; i < names.size(); ++i) {
    int id = plant.FindActuator(names[i]);
    if (id < 0) {
      std::string known;
      for (const auto& a : plant.ActuatorNames())
        known += (known.empty() ? "" : ", ") + a;
      throw InputError("", "controller." + field + "." + std::to_string(i),
                       "the model has no actuator '" + names[i] +
                           "' (actuators: " + known + ")");
    }
    ids.push_back(id);
  }
  return ids;
}

int BindJoint(const Plant& plant, const std::string& name,
              const std::string& field) {
  const mjModel* m = plant.model();
  int id = mj_name2id(m, mjOBJ_JOINT, name.c_str());
  if (id < 0) {
    std::string known;
    for (int j = 0; j < m->njnt; ++j)
      known += (known.empty() ? "" : ", ") + ObjectName(m, mjOBJ_JOINT, j);
    throw InputError("", "controller." + field,
                     "the model has no joint '" + name + "' (joints: " +
                         known + ")");
  }
  return id;
}

ModelPtr LoadControllerModel(const Plant& plant, const std::string& mjcf_path,
                             const std::string& field) {
  const mjModel* plant_model = plant.model();
  if (mjcf_path.empty()) return ModelPtr(mj_copyModel(nullptr, plant_model));
  ModelPtr m;
  try {
    m = LoadModel(mjcf_path);
  } catch (const InputError& e) {
    throw InputError("", "controller." + field, e.what());
  }
  m->opt.timestep = plant_model->opt.timestep;
  return m;
}

std::string ResolveControllerModelPath(const std::string& path,
                                       const std::string& spec_file,
                                       const std::string& field_path) {
  if (path.empty()) return "";
  std::string resolved = ResolveSpecPath(path, DirName(spec_file));
  if (resolved.empty()) {
    throw InputError(spec_file, field_path,
                     "no such MJCF file '" + path +
                         "' (looked beside the spec, in the folders above "
                         "it, in the current folder and in the data folder)");
  }
  return resolved;
}

}  // namespace ortholab
