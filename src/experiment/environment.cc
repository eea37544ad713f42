#include "experiment/environment.h"

#include <algorithm>
#include <cstdio>
#include <memory>
#include <vector>

#include "core/error.h"
#include "core/text.h"

namespace ortholab {
namespace {

const std::vector<std::string>& Fields() {
  static const std::vector<std::string> kFields = {
      "joint.stiffness",      "joint.spring_ref",    "joint.damping",
      "joint.frictionloss",   "joint.armature",      "joint.qpos",
      "joint.qvel",           "tendon.stiffness",    "tendon.damping",
      "tendon.spring_length", "tendon.frictionloss", "body.mass",
      "actuator.gain",        "actuator.bias0",      "actuator.bias1",
      "actuator.bias2",       "actuator.force_min",  "actuator.force_max",
      "equality.active"};
  return kFields;
}

}  // namespace

std::vector<std::string> SettableFields() { return Fields(); }

void CheckSettableField(JsonReader& r, const std::string& element,
                        const std::string& field) {
  std::string key = element + "." + field;
  if (std::find(Fields().begin(), Fields().end(), key) != Fields().end())
    return;
  std::string list;
  for (const auto& f : Fields()) {
    if (f.rfind(element + ".", 0) == 0) {
      list += (list.empty() ? "" : ", ") + f.substr(element.size() + 1);
    }
  }
  r.Fail("field", "expected one of " + list + " for a " + element + ", got \"" +
                      field + "\"");
}

void ResolveEnvironment(EnvironmentSpec& e, const std::string& spec_dir,
                        const std::string& file, const std::string& path) {
  std::stable_sort(e.events.begin(), e.events.end(),
                   [](const ModelSetting& a, const ModelSetting& b) {
                     return a.time_s < b.time_s;
                   });
  if (!e.hand) return;
  const std::string hand_path = JoinPath(JoinPath(path, "hand"), "path");
  for (size_t i = 0; i < e.hand->path.size(); ++i) {
    ResolveSignal(e.hand->path[i], spec_dir, file,
                  JoinPath(hand_path, std::to_string(i)));
  }
}

EnvironmentSpec ParseEnvironment(JsonReader& r, const std::string& spec_dir) {
  EnvironmentSpec e;
  ConfigReader::ReadNested(r, &e);
  ResolveEnvironment(e, spec_dir, r.file(), r.path());
  return e;
}

Json EnvironmentToJson(const EnvironmentSpec& e) { return WriteConfig(e); }

BoundSetting::BoundSetting(const ModelSetting& s, mjModel* m, mjData* d,
                           const std::string& file, const std::string& path)
    : m_(m), value_(s.value), time_s_(s.time_s) {
  static const std::pair<const char*, mjtObj> kTypes[] = {
      {"joint", mjOBJ_JOINT},
      {"tendon", mjOBJ_TENDON},
      {"body", mjOBJ_BODY},
      {"actuator", mjOBJ_ACTUATOR},
      {"equality", mjOBJ_EQUALITY}};
  mjtObj type = mjOBJ_UNKNOWN;
  for (const auto& t : kTypes) {
    if (s.element == t.first) type = t.second;
  }
  int id = mj_name2id(m, type, s.name.c_str());
  if (id < 0) {
    throw InputError(
        file, JoinPath(path, "name"),
        "the model has no " + s.element + " named '" + s.name + "'");
  }
  const std::string& f = s.field;
  const std::string what = s.element + " '" + s.name + "'";
  auto refuse = [&](const std::string& key, const std::string& why) {
    throw InputError(file, JoinPath(path, key), why);
  };
  auto non_negative = [&]() {
    // !(x >= 0) also refuses NaN.
    if (!(s.value >= 0)) {
      refuse("value", "expected " + f + " >= 0, got " +
                          FormatNumber(s.value, kMessageDigits));
    }
  };
  if (s.element == "joint") {
    int q = m->jnt_qposadr[id], v = m->jnt_dofadr[id];
    int type_j = m->jnt_type[id];
    bool scalar = type_j == mjJNT_SLIDE || type_j == mjJNT_HINGE;
    if (!scalar && f != "stiffness") {
      refuse("field", "'" + f + "' needs a slide or hinge joint; '" + s.name +
                          "' is a free or ball joint");
    }
    if (f == "stiffness") target_ = &m->jnt_stiffness[id];
    if (f == "spring_ref") target_ = &m->qpos_spring[q];
    if (f == "damping") target_ = &m->dof_damping[v];
    if (f == "frictionloss") {
      non_negative();  // MuJoCo ignores a negative one
      target_ = &m->dof_frictionloss[v];
    }
    if (f == "armature") {
      non_negative();  // the mass matrix must stay positive definite
      target_ = &m->dof_armature[v];
      refresh_ = true;  // in dof_M0, the mass matrix of simple bodies
    }
    if (f == "qpos") target_ = &d->qpos[q];
    if (f == "qvel") target_ = &d->qvel[v];
  } else if (s.element == "tendon") {
    if (f == "stiffness") target_ = &m->tendon_stiffness[id];
    if (f == "damping") target_ = &m->tendon_damping[id];
    if (f == "spring_length") target_ = &m->tendon_lengthspring[id];
    if (f == "frictionloss") {
      non_negative();
      target_ = &m->tendon_frictionloss[id];
    }
  } else if (s.element == "body") {
    if (!(s.value > 0)) {
      refuse("value", "expected a mass > 0, got " + std::to_string(s.value));
    }
    if (m->body_weldid[id] == 0) {
      refuse("name", what +
                         " is fixed to the world (no joint between them), so "
                         "its mass has no effect on the motion");
    }
    target_ = &m->body_mass[id];
    refresh_ = true;  // body_subtreemass, dof_M0, the inverse weights
  } else if (s.element == "actuator") {
    const bool gain_used = m->actuator_gaintype[id] == mjGAIN_FIXED ||
                           m->actuator_gaintype[id] == mjGAIN_AFFINE;
    const bool bias_used = m->actuator_biastype[id] == mjBIAS_AFFINE;
    if (f == "gain" && !gain_used) {
      refuse("field", what +
                          " has a muscle or user gain; 'gain' sets the first "
                          "parameter of a fixed or affine gain");
    }
    if (f.rfind("bias", 0) == 0 && !bias_used) {
      refuse("field",
             what + (m->actuator_biastype[id] == mjBIAS_NONE
                         ? " has no bias (biastype none), so '" + f +
                               "' would change nothing; give it "
                               "biastype=\"affine\" in the model"
                         : " has a muscle or user bias; '" + f +
                               "' sets a parameter of an affine bias"));
    }
    if (f.rfind("force_", 0) == 0 && !m->actuator_forcelimited[id]) {
      refuse("field", what +
                          " is not force-limited, so MuJoCo ignores its force "
                          "range: give it forcelimited=\"true\" and a "
                          "forcerange in the model");
    }
    if (f == "gain") target_ = &m->actuator_gainprm[id * mjNGAIN];
    if (f == "bias0") target_ = &m->actuator_biasprm[id * mjNBIAS];
    if (f == "bias1") target_ = &m->actuator_biasprm[id * mjNBIAS + 1];
    if (f == "bias2") target_ = &m->actuator_biasprm[id * mjNBIAS + 2];
    if (f == "force_min") target_ = &m->actuator_forcerange[2 * id];
    if (f == "force_max") target_ = &m->actuator_forcerange[2 * id + 1];
  } else if (s.element == "equality") {
    flag_ = &m->eq_active[id];
  }
  ORTHOLAB_CHECK(target_ != nullptr || flag_ != nullptr,
                 "unbound setting " + s.element + "." + f);
}

void BoundSetting::Apply() const {
  if (flag_ != nullptr) {
    *flag_ = value_ != 0.0;
  } else {
    *target_ = value_;
  }
  if (refresh_) RefreshDerivedConstants(m_);
}

void RefreshDerivedConstants(mjModel* m) {
  std::vector<mjtNum> lengthspring(m->tendon_lengthspring,
                                   m->tendon_lengthspring + m->ntendon);
  std::unique_ptr<mjData, void (*)(mjData*)> scratch(mj_makeData(m),
                                                     mj_deleteData);
  ORTHOLAB_CHECK(scratch != nullptr, "mj_makeData failed");
  mj_setConst(m, scratch.get());
  std::copy(lengthspring.begin(), lengthspring.end(), m->tendon_lengthspring);
}

}  // namespace ortholab
