#include "model/binding.h"

#include "core/error.h"
#include "core/json_reader.h"
#include "core/paths.h"

namespace ortholab {

int BindChannel(const PlantView& plant, const std::string& name,
                const std::string& field) {
  int adr = plant.FindChannel(name);
  if (adr < 0) {
    throw InputError("", field, plant.MissingChannelMessage(name));
  }
  return adr;
}

std::vector<int> BindActuators(const PlantView& plant,
                               const std::vector<std::string>& names,
                               const std::string& field) {
  if (names.empty()) {
    throw InputError("", field, "expected at least one actuator");
  }
  std::vector<int> ids;
  for (size_t i = 0; i < names.size(); ++i) {
    int id = plant.FindActuator(names[i]);
    if (id < 0) {
      std::string known;
      for (const auto& a : plant.ActuatorNames())
        known += (known.empty() ? "" : ", ") + a;
      throw InputError("", JoinPath(field, std::to_string(i)),
                       "the model has no actuator '" + names[i] +
                           "' (actuators: " + known + ")");
    }
    ids.push_back(id);
  }
  return ids;
}

namespace {

int JointOrThrow(const mjModel* m, const std::string& name,
                 const std::string& field) {
  const int id = mj_name2id(m, mjOBJ_JOINT, name.c_str());
  if (id < 0) {
    std::string known;
    for (int j = 0; j < m->njnt; ++j)
      known += (known.empty() ? "" : ", ") + ObjectName(m, mjOBJ_JOINT, j);
    throw InputError(
        "", field,
        "the model has no joint '" + name + "' (joints: " + known + ")");
  }
  return id;
}

}  // namespace

int BindJoint(const PlantView& plant, const std::string& name,
              const std::string& field) {
  return JointOrThrow(plant.model(), name, field);
}

int BindScalarJoint(const mjModel* m, const std::string& name,
                    const std::string& field) {
  const int id = JointOrThrow(m, name, field);
  if (m->jnt_type[id] != mjJNT_HINGE && m->jnt_type[id] != mjJNT_SLIDE) {
    throw InputError("", field,
                     "joint '" + name + "' is not a hinge or slide joint");
  }
  return id;
}

namespace {

// Why `own` cannot stand in for `plant` ("" when it can). Controllers copy
// the plant's state and controls into an mjData of their own model and use
// the plant's joint, actuator and body ids there, so joints (names and
// types), actuators and bodies (names) must match in number and order; masses,
// inertias, lengths, damping and the like may differ.
std::string LayoutMismatch(const mjModel* plant, const mjModel* own) {
  auto count = [](const char* what, int own_n, int plant_n) {
    return "it has " + std::to_string(own_n) + " " + what + ", the plant " +
           std::to_string(plant_n);
  };
  if (own->njnt != plant->njnt) return count("joints", own->njnt, plant->njnt);
  for (int j = 0; j < own->njnt; ++j) {
    const std::string a = ObjectName(own, mjOBJ_JOINT, j);
    const std::string b = ObjectName(plant, mjOBJ_JOINT, j);
    if (a != b || own->jnt_type[j] != plant->jnt_type[j]) {
      return "its joint " + std::to_string(j) + " is '" + a +
             "', the plant's '" + b + "'" +
             (a == b ? " (another joint type)" : "");
    }
  }
  if (own->nu != plant->nu) return count("actuators", own->nu, plant->nu);
  for (int u = 0; u < own->nu; ++u) {
    const std::string a = ObjectName(own, mjOBJ_ACTUATOR, u);
    const std::string b = ObjectName(plant, mjOBJ_ACTUATOR, u);
    if (a != b) {
      return "its actuator " + std::to_string(u) + " is '" + a +
             "', the plant's '" + b + "'";
    }
  }
  if (own->na != plant->na) {
    return count("activation states", own->na, plant->na);
  }
  if (own->nbody != plant->nbody) {
    return count("bodies", own->nbody, plant->nbody);
  }
  for (int b = 0; b < own->nbody; ++b) {
    const std::string a = ObjectName(own, mjOBJ_BODY, b);
    const std::string p = ObjectName(plant, mjOBJ_BODY, b);
    if (a != p) {
      return "its body " + std::to_string(b) + " is '" + a +
             "', the plant's '" + p + "'";
    }
  }
  if (own->nmocap != plant->nmocap) {
    return count("mocap bodies", own->nmocap, plant->nmocap);
  }
  return "";
}

}  // namespace

ModelPtr LoadControllerModel(const PlantView& plant,
                             const std::string& mjcf_path,
                             const std::string& field) {
  const mjModel* plant_model = plant.model();
  if (mjcf_path.empty()) return ModelPtr(mj_copyModel(nullptr, plant_model));
  ModelPtr m;
  try {
    m = LoadModel(mjcf_path);
  } catch (const InputError& e) {
    throw InputError("", field, e.what());
  }
  const std::string why = LayoutMismatch(plant_model, m.get());
  if (!why.empty()) {
    throw InputError("", field,
                     mjcf_path +
                         ": expected a model of the plant (its joints, "
                         "actuators and bodies in the same order; only "
                         "parameters may differ), but " +
                         why);
  }
  // It predicts the plant's steps: the same timestep and integrator.
  m->opt.timestep = plant_model->opt.timestep;
  m->opt.integrator = plant_model->opt.integrator;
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
