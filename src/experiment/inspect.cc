#include "experiment/inspect.h"

#include <cstdio>
#include <exception>
#include <memory>

#include "controllers/registry.h"
#include "core/error.h"
#include "core/input.h"
#include "core/text.h"
#include "experiment/observation.h"
#include "experiment/spec.h"
#include "plant/plant.h"

namespace ortholab {
namespace {

// MJCF element names, in mjtSensor order (MuJoCo 2.2.2).
const char* const kSensorTypes[] = {"touch",
                                    "accelerometer",
                                    "velocimeter",
                                    "gyro",
                                    "force",
                                    "torque",
                                    "magnetometer",
                                    "rangefinder",
                                    "jointpos",
                                    "jointvel",
                                    "tendonpos",
                                    "tendonvel",
                                    "actuatorpos",
                                    "actuatorvel",
                                    "actuatorfrc",
                                    "ballquat",
                                    "ballangvel",
                                    "jointlimitpos",
                                    "jointlimitvel",
                                    "jointlimitfrc",
                                    "tendonlimitpos",
                                    "tendonlimitvel",
                                    "tendonlimitfrc",
                                    "framepos",
                                    "framequat",
                                    "framexaxis",
                                    "frameyaxis",
                                    "framezaxis",
                                    "framelinvel",
                                    "frameangvel",
                                    "framelinacc",
                                    "frameangacc",
                                    "subtreecom",
                                    "subtreelinvel",
                                    "subtreeangmom",
                                    "clock",
                                    "user"};

std::string SensorType(int type) {
  const int n = sizeof(kSensorTypes) / sizeof(kSensorTypes[0]);
  return type >= 0 && type < n ? kSensorTypes[type]
                               : "type" + std::to_string(type);
}

std::optional<std::vector<double>> Range2(bool limited, const double* r) {
  if (!limited) return std::nullopt;
  return std::vector<double>{r[0], r[1]};
}

nlohmann::ordered_json RangeJson(const std::optional<std::vector<double>>& r) {
  return r ? nlohmann::ordered_json(*r) : nlohmann::ordered_json("unlimited");
}

// ---------------------------------------------------------------------------
// What the built-in controller types need from a model: one row per spec
// field. A field holds a name or a list of names; entry i of a per-joint
// list belongs to joint i of `joints_field`.

enum class Need {
  kJoint,            // a hinge or slide joint
  kTorqueMotor,      // an actuator of kind motor on joint i
  kUnitTorqueMotor,  // the same with gear 1 and gain 1 (tau = ctrl)
  kPositionServo,    // an actuator of kind position
  kJointPosChannel,  // a position channel of joint i
  kJointVelChannel,  // a velocity channel of joint i
  kForceChannel,     // a force channel
  kPositionChannel,  // a position channel of the joint the actuator drives
  kSite,             // a site
};

struct Rule {
  const char* types;  // the controller types it applies to, space-separated
  const char* field;
  Need need;
  // The list naming each entry's joint ("joints"), or for kPositionChannel
  // the actuator list whose first entry's joint it measures; "" for none.
  const char* joints_field;
  // Checked only when this list field is non-empty ("" for always).
  const char* only_if;
  const char* needs;  // for ControllerNeeds and the problem text
};

const Rule kRules[] = {
    {"pid3 mpc", "joints", Need::kJoint, "", "",
     "hinge or slide joints to move"},
    {"pid3", "actuators", Need::kTorqueMotor, "joints", "",
     "torque motors on the moved joints"},
    {"mpc", "actuators", Need::kUnitTorqueMotor, "joints", "",
     "torque motors with gear 1 on the moved joints (tau = ctrl)"},
    {"pid3 mpc", "position_signals", Need::kJointPosChannel, "joints", "",
     "a position channel of each moved joint"},
    {"pid3 mpc", "velocity_signals", Need::kJointVelChannel, "joints", "",
     "a velocity channel of each moved joint"},
    {"mpc", "output_site", Need::kSite, "", "output_axes",
     "an output site when output_axes bounds the end effector"},
    {"impedance adaptive_impedance", "actuators", Need::kPositionServo, "", "",
     "position actuators (servos) to command x_c to"},
    {"impedance adaptive_impedance", "force_signal", Need::kForceChannel, "",
     "", "a contact force channel"},
    {"impedance adaptive_impedance", "position_signal", Need::kPositionChannel,
     "actuators", "", "a position channel of the driven joint"},
    {"admittance", "force_signals", Need::kForceChannel, "", "",
     "the wrist force channels"},
    {"admittance", "force_site", Need::kSite, "", "",
     "the wrist force sensor's site"},
    {"admittance", "site", Need::kSite, "", "",
     "the end-effector site the IK moves"},
};

// Whether `rule` is one of controller `type`'s (its types are
// space-separated).
bool AppliesTo(const Rule& rule, const std::string& type) {
  const std::string types = std::string(" ") + rule.types + " ";
  return types.find(" " + type + " ") != std::string::npos;
}

// Names under `key`: a string is one, a list of strings each.
std::vector<std::string> Names(const Json& config, const char* key) {
  std::vector<std::string> out;
  if (!config.contains(key)) return out;
  const Json& v = config[key];
  if (v.is_string()) out.push_back(v.get<std::string>());
  if (v.is_array()) {
    for (const auto& x : v) {
      if (x.is_string()) out.push_back(x.get<std::string>());
    }
  }
  return out;
}

// The MJCF element an actuator of `kind` comes from.
std::string Element(const std::string& kind) {
  return kind == "general" ? "<general>" : "<" + kind + ">";
}

std::string List(const mjModel* m, mjtObj type, int n) {
  std::string s;
  for (int i = 0; i < n; ++i)
    s += (s.empty() ? "" : ", ") + ObjectName(m, type, i);
  return s.empty() ? "none" : s;
}

// The joint an actuator drives, or -1.
int ActuatorJoint(const mjModel* m, int a) {
  if (m->actuator_trntype[a] != mjTRN_JOINT &&
      m->actuator_trntype[a] != mjTRN_JOINTINPARENT)
    return -1;
  return m->actuator_trnid[2 * a];
}

// "controller.actuators.1" -> "controller.actuators": a field without its
// list index.
std::string FieldRoot(std::string path) {
  size_t dot = path.rfind('.');
  if (dot != std::string::npos && dot + 1 < path.size() &&
      path.find_first_not_of("0123456789", dot + 1) == std::string::npos)
    path.erase(dot);
  return path;
}

class FitChecker {
 public:
  FitChecker(const mjModel* m, const Plant& plant) : m_(m), plant_(plant) {}

  // Applies the rules of config["type"] under `prefix` ("" or "inner."),
  // then of a nested `inner` controller.
  void Apply(const std::string& type, const Json& config,
             const std::string& prefix) {
    for (const Rule& rule : kRules) {
      if (!AppliesTo(rule, type)) continue;
      if (rule.only_if[0] != '\0' &&
          !(config.contains(rule.only_if) && config[rule.only_if].is_array() &&
            !config[rule.only_if].empty()))
        continue;
      const std::vector<std::string> names = Names(config, rule.field);
      const bool list =
          config.contains(rule.field) && config[rule.field].is_array();
      for (size_t i = 0; i < names.size(); ++i) {
        std::string field = "controller." + prefix + rule.field;
        if (list) field += "." + std::to_string(i);
        Check(rule, type, config, names[i], i, field);
      }
    }
    if (config.contains("inner") && config["inner"].is_object() &&
        config["inner"].contains("type") &&
        config["inner"]["type"].is_string()) {
      Apply(config["inner"]["type"].get<std::string>(), config["inner"],
            prefix + "inner.");
    }
  }

  std::vector<ModelProblem> problems;

 private:
  void Add(const std::string& field, std::string problem, std::string fix) {
    problems.push_back({field, std::move(problem), std::move(fix)});
  }

  // Joint entry i belongs to, or "" when the rule has none.
  std::string JointOf(const Rule& rule, const Json& config, size_t i) const {
    if (rule.joints_field[0] == '\0') return "";
    std::vector<std::string> names = Names(config, rule.joints_field);
    if (rule.need == Need::kPositionChannel) {
      if (names.empty()) return "";
      int a = mj_name2id(m_, mjOBJ_ACTUATOR, names[0].c_str());
      int j = a < 0 ? -1 : ActuatorJoint(m_, a);
      return j < 0 ? "" : ObjectName(m_, mjOBJ_JOINT, j);
    }
    return i < names.size() ? names[i] : "";
  }

  bool IsScalarJoint(const std::string& joint) const {
    int j = mj_name2id(m_, mjOBJ_JOINT, joint.c_str());
    return j >= 0 &&
           (m_->jnt_type[j] == mjJNT_HINGE || m_->jnt_type[j] == mjJNT_SLIDE);
  }

  void Check(const Rule& rule, const std::string& type, const Json& config,
             const std::string& name, size_t i, const std::string& field) {
    const std::string joint = JointOf(rule, config, i);
    switch (rule.need) {
      case Need::kJoint:
        CheckJoint(name, field);
        break;
      case Need::kTorqueMotor:
      case Need::kUnitTorqueMotor:
      case Need::kPositionServo:
        CheckActuator(rule, type, name, joint, field);
        break;
      case Need::kJointPosChannel:
      case Need::kJointVelChannel:
      case Need::kPositionChannel:
      case Need::kForceChannel:
        CheckChannel(rule, config, name, joint, field);
        break;
      case Need::kSite:
        if (mj_name2id(m_, mjOBJ_SITE, name.c_str()) < 0) {
          Add(field,
              "no site '" + name +
                  "' (sites: " + List(m_, mjOBJ_SITE, m_->nsite) + "); " +
                  type + " needs " + rule.needs,
              "add `<site name=\"" + name +
                  "\"/>` to the body it belongs to, or set " + field +
                  " to one of the model's sites");
        }
        break;
    }
  }

  void CheckJoint(const std::string& name, const std::string& field) {
    int j = mj_name2id(m_, mjOBJ_JOINT, name.c_str());
    if (j < 0) {
      Add(field,
          "no joint '" + name +
              "' (joints: " + List(m_, mjOBJ_JOINT, m_->njnt) + ")",
          "set " + field + " to one of the model's joints");
    } else if (!IsScalarJoint(name)) {
      Add(field,
          "joint '" + name + "' is a " + JointTypeName(m_->jnt_type[j]) +
              " joint; the trackers move hinge and slide joints only",
          "model it as hinge or slide joints, or leave it out of " + field);
    }
  }

  void CheckActuator(const Rule& rule, const std::string& type,
                     const std::string& name, const std::string& joint,
                     const std::string& field) {
    const bool unit = rule.need == Need::kUnitTorqueMotor;
    const bool motor = unit || rule.need == Need::kTorqueMotor;
    const std::string wanted = motor ? "motor" : "position";
    const std::string target =
        joint.empty() ? "JOINT" : joint;  // placeholder in the fix
    int a = mj_name2id(m_, mjOBJ_ACTUATOR, name.c_str());
    if (a < 0) {
      Add(field,
          "no actuator '" + name +
              "' (actuators: " + List(m_, mjOBJ_ACTUATOR, m_->nu) + "); " +
              type + " needs " + rule.needs,
          motor ? "add `<motor name=\"" + name + "\" joint=\"" + target +
                      "\" gear=\"1\"/>` or set " + field +
                      " to one of the model's actuators"
                : "add `<position name=\"" + name + "\" joint=\"" + target +
                      "\" kp=\"...\"/>` or set " + field +
                      " to one of the model's actuators");
      return;
    }
    const std::string kind = ActuatorKind(m_, a);
    if (kind != wanted) {
      const std::string what = kind == "motor"      ? "a torque motor"
                               : kind == "position" ? "a position servo"
                               : kind == "velocity" ? "a velocity servo"
                                                    : "a general actuator";
      std::string fix;
      if (motor) {
        fix = kind == "general"
                  ? "make it a plain torque motor: `<motor>` (or `<general>` "
                    "with gaintype=\"fixed\", biastype=\"none\" and no "
                    "dyntype)"
                  : "replace `" + Element(kind) + "` by `<motor>`";
      } else {
        fix = "replace `" + Element(kind) +
              "` by `<position kp=\"...\">` (or a `<general>` with "
              "biastype=\"affine\" and biasprm=\"0 -kp -kv\")";
      }
      Add(field, name + " is " + what + "; " + type + " needs " + rule.needs,
          fix);
      return;
    }
    if (motor && !joint.empty()) {
      int j = mj_name2id(m_, mjOBJ_JOINT, joint.c_str());
      if (j >= 0 && ActuatorJoint(m_, a) != j) {
        int driven = ActuatorJoint(m_, a);
        Add(field,
            name + " drives " +
                (driven < 0 ? std::string("no joint")
                            : "joint " + ObjectName(m_, mjOBJ_JOINT, driven)) +
                ", not joint " + joint,
            "set joint=\"" + joint + "\" on actuator " + name +
                ", or list the actuator that drives " + joint + " in " +
                FieldRoot(field));
      }
    }
    const double gear = m_->actuator_gear[6 * a];
    const double gain = m_->actuator_gainprm[mjNGAIN * a];
    if (motor && gear * gain == 0.0) {
      Add(field, name + " has zero gear or gain: its control moves nothing",
          "give it a non-zero gear (e.g. gear=\"1\")");
    } else if (unit && (gear != 1.0 || gain != 1.0)) {
      char buf[128];
      std::snprintf(buf, sizeof(buf), " has gear %.6g and gain %.6g; ", gear,
                    gain);
      Add(field, name + buf + type + " needs " + rule.needs,
          "set gear=\"1\" on " + name +
              " (and give its ctrlrange in N m of joint torque)");
    }
  }

  void CheckChannel(const Rule& rule, const Json& config,
                    const std::string& name, const std::string& joint,
                    const std::string& field) {
    if (plant_.FindChannel(name) >= 0) return;
    const std::string missing = plant_.MissingChannelMessage(name);
    const bool scalar = !joint.empty() && IsScalarJoint(joint);
    std::string fix;
    std::string problem = missing;
    switch (rule.need) {
      case Need::kJointPosChannel:
      case Need::kPositionChannel:
      case Need::kJointVelChannel: {
        const bool vel = rule.need == Need::kJointVelChannel;
        const std::string sensor = vel ? "jointvel" : "jointpos";
        const std::string channel = vel ? "qvel." : "qpos.";
        if (!joint.empty()) {
          problem =
              "no " + sensor + " sensor '" + name + "' for joint " + joint;
          fix = "add `<" + sensor + " name=\"" + name + "\" joint=\"" + joint +
                "\"/>`" +
                (scalar
                     ? " or use the derived channel " + channel + joint +
                           " (set " + field + " to \"" + channel + joint + "\")"
                     : "");
        } else {
          fix = "add a `<" + sensor + ">` sensor named " + name +
                ", or name a " + channel + "JOINT channel in " + field;
        }
        break;
      }
      default: {  // force
        const size_t n = name.size();
        const bool axis =
            n > 2 && name[n - 2] == '_' &&
            (name[n - 1] == 'x' || name[n - 1] == 'y' || name[n - 1] == 'z');
        std::vector<std::string> sites = Names(config, "force_site");
        const std::string site = sites.empty() ? "SITE" : sites[0];
        problem = missing;
        fix = axis ? "add `<force name=\"" + name.substr(0, n - 2) +
                         "\" site=\"" + site + "\"/>` (channels " +
                         name.substr(0, n - 2) + "_x/_y/_z)"
                   : "add a force sensor named " + name +
                         " (e.g. `<actuatorfrc name=\"" + name +
                         "\" actuator=\"...\"/>`), or a channel of that "
                         "name in the spec's sensors.derived";
        break;
      }
    }
    Add(field, problem, fix);
  }

  const mjModel* m_;
  const Plant& plant_;
};

// What an actuator's transmission acts on: a type name and its object.
struct Transmission {
  const char* type;
  mjtObj object;
};

Transmission TransmissionOf(int trntype) {
  switch (trntype) {
    case mjTRN_JOINT:
    case mjTRN_JOINTINPARENT:
      return {"joint", mjOBJ_JOINT};
    case mjTRN_SLIDERCRANK:
      return {"slidercrank", mjOBJ_SITE};
    case mjTRN_TENDON:
      return {"tendon", mjOBJ_TENDON};
    case mjTRN_SITE:
      return {"site", mjOBJ_SITE};
    case mjTRN_BODY:
      return {"body", mjOBJ_BODY};
  }
  return {"undefined", mjOBJ_UNKNOWN};
}

}  // namespace

std::string ActuatorKind(const mjModel* m, int a) {
  const mjtNum* gain = m->actuator_gainprm + mjNGAIN * a;
  const mjtNum* bias = m->actuator_biasprm + mjNBIAS * a;
  if (m->actuator_dyntype[a] != mjDYN_NONE ||
      m->actuator_gaintype[a] != mjGAIN_FIXED)
    return "general";
  if (m->actuator_biastype[a] == mjBIAS_NONE) return "motor";
  if (m->actuator_biastype[a] != mjBIAS_AFFINE) return "general";
  if (gain[0] != 0 && bias[1] == -gain[0]) return "position";
  if (gain[0] != 0 && bias[1] == 0 && bias[2] == -gain[0]) return "velocity";
  return "general";
}

ModelInfo DescribeModel(const mjModel* m) {
  ModelInfo info;
  info.timestep_s = m->opt.timestep;
  switch (m->opt.integrator) {
    case mjINT_RK4:
      info.integrator = "RK4";
      break;
    case mjINT_IMPLICIT:
      info.integrator = "implicit";
      break;
    default:
      info.integrator = "Euler";
  }
  for (int j = 0; j < m->njnt; ++j) {
    info.joints.push_back({ObjectName(m, mjOBJ_JOINT, j),
                           JointTypeName(m->jnt_type[j]),
                           Range2(m->jnt_limited[j], m->jnt_range + 2 * j)});
  }
  for (int a = 0; a < m->nu; ++a) {
    ActuatorInfo ai;
    ai.name = ObjectName(m, mjOBJ_ACTUATOR, a);
    ai.kind = ActuatorKind(m, a);
    const int id = m->actuator_trnid[2 * a];
    const Transmission t = TransmissionOf(m->actuator_trntype[a]);
    ai.target_type = t.type;
    if (t.object != mjOBJ_UNKNOWN) ai.target = ObjectName(m, t.object, id);
    const mjtNum* gear = m->actuator_gear + 6 * a;
    bool all = false;
    for (int k = 1; k < 6; ++k) all |= gear[k] != 0;
    ai.gear.assign(gear, gear + (all ? 6 : 1));
    ai.ctrlrange =
        Range2(m->actuator_ctrllimited[a], m->actuator_ctrlrange + 2 * a);
    ai.forcerange =
        Range2(m->actuator_forcelimited[a], m->actuator_forcerange + 2 * a);
    info.actuators.push_back(std::move(ai));
  }
  for (int s = 0; s < m->nsensor; ++s) {
    SensorInfo si;
    si.name = ObjectName(m, mjOBJ_SENSOR, s);
    si.type = SensorType(m->sensor_type[s]);
    int type = m->sensor_objtype[s];
    if (type == mjOBJ_XBODY) type = mjOBJ_BODY;
    if (type != mjOBJ_UNKNOWN && m->sensor_objid[s] >= 0) {
      const char* t = mju_type2Str(type);
      si.object_type = t != nullptr ? t : "object";
      si.object = ObjectName(m, static_cast<mjtObj>(type), m->sensor_objid[s]);
    }
    si.dim = m->sensor_dim[s];
    info.sensors.push_back(std::move(si));
  }
  return info;
}

nlohmann::ordered_json ModelInfoToJson(const ModelInfo& info) {
  using J = nlohmann::ordered_json;
  J joints = J::array(), actuators = J::array(), sensors = J::array();
  for (const auto& j : info.joints) {
    joints.push_back(
        J{{"name", j.name}, {"type", j.type}, {"range", RangeJson(j.range)}});
  }
  for (const auto& a : info.actuators) {
    J gear = a.gear.size() == 1 ? J(a.gear[0]) : J(a.gear);
    actuators.push_back(J{{"name", a.name},
                          {"kind", a.kind},
                          {"target_type", a.target_type},
                          {"target", a.target},
                          {"gear", gear},
                          {"ctrlrange", RangeJson(a.ctrlrange)},
                          {"forcerange", RangeJson(a.forcerange)}});
  }
  for (const auto& s : info.sensors) {
    sensors.push_back(J{{"name", s.name},
                        {"type", s.type},
                        {"object_type", s.object_type},
                        {"object", s.object},
                        {"dim", s.dim}});
  }
  return J{{"timestep_s", info.timestep_s},
           {"integrator", info.integrator},
           {"joints", joints},
           {"actuators", actuators},
           {"sensors", sensors}};
}

std::vector<ModelProblem> CheckControllerFit(const ControllerSpec& spec,
                                             const mjModel* m,
                                             const std::string& mjcf_path) {
  Plant plant(m, mjcf_path);
  BindControllerChannels(spec.ConfigJson(), &plant);
  FitChecker rules(m, plant);
  rules.Apply(spec.type, spec.ConfigJson(), "");
  std::vector<ModelProblem> problems = rules.problems;

  // Any type: bind it. Reset stops at its first error, which after a rule's
  // problem is most likely that problem again (under another field, say),
  // so it is reported only when the rules found nothing.
  if (!problems.empty()) return problems;
  std::string field, message;
  try {
    ControllerContext context;
    context.period_s = plant.model()->opt.timestep;
    ResetController(*MakeController(spec, context, "", "controller"), plant,
                    "");
  } catch (const InputError& e) {
    field = e.path();
    message = e.message();
  } catch (const std::exception& e) {
    field = "controller";
    message = e.what();
  }
  if (!message.empty()) {
    const std::string what =
        field == "timestep"
            ? "the model's `<option timestep=\"...\"/>` (or the spec's "
              "timestep)"
            : "the model or " + field;
    problems.push_back(
        {field, message,
         "change " + what +
             " (this is the controller's own check; it stops at the first "
             "problem, so run inspect again after fixing it)"});
  }
  return problems;
}

std::optional<Json> GuessControllerConfig(const std::string& type,
                                          const mjModel* m,
                                          std::vector<std::string>* notes) {
  if (type == "admittance") {
    std::optional<Json> inner = GuessControllerConfig("pid3", m, notes);
    if (!inner) return std::nullopt;
    (*inner)["type"] = "pid3";
    return Json{{"type", type}, {"inner", *inner}};
  }
  bool tracker = false;
  for (const Rule& rule : kRules) {
    tracker |= AppliesTo(rule, type) && rule.need == Need::kJoint;
  }
  const ControllerEntry* entry = FindController(type);
  if (!tracker || !entry) return std::nullopt;

  // The sensor of `sensor_type` on joint j, or the joint channel.
  auto channel = [&](int j, int sensor_type, const char* prefix,
                     const char* element) {
    for (int s = 0; s < m->nsensor; ++s) {
      if (m->sensor_type[s] == sensor_type && m->sensor_objid[s] == j &&
          m->sensor_dim[s] == 1)
        return ObjectName(m, mjOBJ_SENSOR, s);
    }
    const std::string joint = ObjectName(m, mjOBJ_JOINT, j);
    notes->push_back(joint + " has no " + element +
                     " sensor: using the derived channel " + prefix + joint +
                     " (or add `<" + element + " joint=\"" + joint + "\"/>`)");
    return prefix + joint;
  };
  Json joints = Json::array(), actuators = Json::array(),
       positions = Json::array(), velocities = Json::array();
  for (int j = 0; j < m->njnt; ++j) {
    if (m->jnt_type[j] != mjJNT_HINGE && m->jnt_type[j] != mjJNT_SLIDE)
      continue;
    int chosen = -1;
    for (int a = 0; a < m->nu; ++a) {
      if (ActuatorJoint(m, a) != j) continue;
      if (chosen < 0 ||
          (ActuatorKind(m, a) == "motor" && ActuatorKind(m, chosen) != "motor"))
        chosen = a;
    }
    if (chosen < 0) continue;
    joints.push_back(ObjectName(m, mjOBJ_JOINT, j));
    actuators.push_back(ObjectName(m, mjOBJ_ACTUATOR, chosen));
    positions.push_back(channel(j, mjSENS_JOINTPOS, "qpos.", "jointpos"));
    velocities.push_back(channel(j, mjSENS_JOINTVEL, "qvel.", "jointvel"));
  }
  if (joints.empty()) return std::nullopt;
  Json config = {{"type", type},
                 {"joints", joints},
                 {"actuators", actuators},
                 {"position_signals", positions},
                 {"velocity_signals", velocities}};
  std::string repeated;
  for (const FieldDoc& f : entry->fields) {
    const Json& d = f.default_value;
    const bool per_joint =
        f.range.find("per joint: one number") != std::string::npos;
    if ((!per_joint && f.range.find("one per entry") == std::string::npos) ||
        !d.is_array() || d.empty() || !d[0].is_number() ||
        d.size() == joints.size())
      continue;
    // One number applies to every joint where the field takes one.
    config[f.name] =
        per_joint ? d[0] : Json(std::vector<Json>(joints.size(), d[0]));
    repeated += (repeated.empty() ? "" : ", ") + f.name;
  }
  std::string moved;
  for (const auto& j : joints)
    moved += (moved.empty() ? "" : ", ") + j.get<std::string>();
  notes->insert(notes->begin(),
                "no --config: moving every joint an actuator drives (" + moved +
                    ")" +
                    (repeated.empty() ? ""
                                      : "; " + repeated +
                                            " repeat their default's first "
                                            "value per joint"));
  return config;
}

Json StartingSpec(const ControllerSpec& spec, const mjModel* m,
                  const std::string& model, const std::string& name) {
  const Json config = ControllerSpecToJson(spec);
  ControllerContext context;
  context.period_s = m->opt.timestep;
  const int channels =
      MakeController(spec, context, "", "controller")->reference_size();
  auto constant = [](double v) {
    return Json{{"type", "constant"}, {"value", v}};
  };
  auto step = [](double from, double to) {
    return Json{
        {"type", "step"}, {"initial", from}, {"final", to}, {"start_s", 0.2}};
  };
  Json reference = Json::array();
  std::string signal;
  const Json* joints = config.contains("joints") ? &config["joints"] : nullptr;
  const bool tracker = joints != nullptr && joints->is_array() &&
                       !joints->empty() &&
                       channels == 2 * static_cast<int>(joints->size()) &&
                       config.contains("position_signals");
  if (tracker) {
    for (size_t i = 0; i < joints->size(); ++i) {
      const int j =
          mj_name2id(m, mjOBJ_JOINT, (*joints)[i].get<std::string>().c_str());
      const double q0 = j >= 0 ? m->qpos0[m->jnt_qposadr[j]] : 0.0;
      if (i > 0) {
        reference.push_back(constant(q0));
        continue;
      }
      double to = q0 + 0.1;
      if (j >= 0 && m->jnt_limited[j] && to > m->jnt_range[2 * j + 1])
        to = q0 - 0.1;
      reference.push_back(step(q0, to));
    }
    for (size_t i = 0; i < joints->size(); ++i)
      reference.push_back(constant(0.0));
    signal = config["position_signals"][0].get<std::string>();
  } else {
    for (int i = 0; i < channels; ++i)
      reference.push_back(i == 0 ? step(0.0, 1.0) : constant(0.0));
    for (auto it = config.begin(); it != config.end() && signal.empty(); ++it) {
      const std::string& key = it.key();
      if (key.size() > 7 && key.compare(key.size() - 7, 7, "_signal") == 0 &&
          it->is_string() && !it->get<std::string>().empty())
        signal = it->get<std::string>();
    }
    if (signal.empty() && m->nsensor > 0)
      signal = ObjectName(m, mjOBJ_SENSOR, 0);
  }
  Json out = {{"schema_version", kSpecSchemaVersion},
              {"name", name},
              {"model", model},
              {"duration", 1.0},
              {"timestep", m->opt.timestep},
              {"controller", config},
              {"reference", reference}};
  Json metrics = {{"t0_s", 0.2}};
  if (!signal.empty()) metrics["signal"] = signal;
  metrics["reference"] = channels == 1 ? "ref" : "ref_0";
  out["metrics"] = metrics;
  return out;
}

std::vector<std::string> ControllerNeeds(const std::string& type) {
  std::vector<std::string> out;
  for (const Rule& rule : kRules) {
    if (AppliesTo(rule, type))
      out.push_back(std::string(rule.field) + ": " + rule.needs);
  }
  return out;
}

ControllerSpec InspectControllerSpec(const std::string& controller,
                                     const std::string& config,
                                     const mjModel* model,
                                     std::vector<std::string>* notes) {
  Json doc = Json::object();
  std::string label = "--config";
  if (!config.empty()) {
    const std::string text(Trim(config));
    if (!text.empty() && text[0] == '{') {
      doc = ParseJsonText(text, "--config");
    } else {
      doc = ReadJsonFile(config);
      label = config;
    }
    if (!doc.is_object())
      throw InputError(label, "", "expected a controller spec object");
  }
  if (!controller.empty()) {
    if (doc.contains("type") && doc["type"] != Json(controller)) {
      throw InputError(label, "controller.type",
                       "is " + doc["type"].dump() + ", --controller says '" +
                           controller + "'");
    }
    doc["type"] = controller;
  } else if (!doc.contains("type")) {
    throw InputError(label, "", "needs --controller TYPE or a \"type\" key");
  }
  try {
    return ParseControllerSpec(doc, label, "controller");
  } catch (const InputError& e) {
    if (!config.empty()) throw;
    // The defaults alone do not make a spec (a tracker has no default
    // joints): guess one from the model, else say how to give one.
    std::vector<std::string> guessed;
    std::optional<Json> guess =
        GuessControllerConfig(controller, model, &guessed);
    if (guess) {
      try {
        ControllerSpec spec = ParseControllerSpec(*guess, "", "controller");
        *notes = guessed;
        return spec;
      } catch (const InputError&) {
        // Fall through to the defaults' error.
      }
    }
    throw InputError("", e.path(),
                     e.message() + " (the defaults of '" + controller +
                         "' are not enough: give --config '{\"" +
                         e.path().substr(e.path().find('.') + 1) +
                         "\": ...}' or a file)");
  }
}

nlohmann::ordered_json InspectJson(const std::string& model_path,
                                   const ModelInfo& info,
                                   const ControllerSpec* spec,
                                   const std::vector<std::string>& notes,
                                   const std::vector<ModelProblem>& problems) {
  nlohmann::ordered_json doc = {{"model", model_path}};
  const nlohmann::ordered_json model_json = ModelInfoToJson(info);
  for (const auto& [key, value] : model_json.items()) doc[key] = value;
  if (spec) {
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const auto& p : problems) {
      list.push_back(
          {{"field", p.field}, {"problem", p.problem}, {"fix", p.fix}});
    }
    doc["controller"] = {{"type", spec->type},
                         {"config", ControllerSpecToJson(*spec)},
                         {"notes", notes},
                         {"fits", problems.empty()},
                         {"problems", list}};
  }
  return doc;
}

namespace {

// period_s is read by the registry for every type, so it is listed with
// each type's own fields.
FieldDoc PeriodField() {
  return {"period_s",
          "number or null",
          "s",
          "> 0",
          "control period, a whole multiple of the timestep (null: every "
          "step); every controller takes it",
          nullptr};
}

}  // namespace

std::vector<FieldDoc> ControllerFields(const ControllerEntry& e) {
  std::vector<FieldDoc> fields = e.fields;
  fields.push_back(PeriodField());
  return fields;
}

nlohmann::ordered_json ControllerDocJson(const ControllerEntry& e) {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const auto& f : ControllerFields(e)) {
    list.push_back(nlohmann::ordered_json{{"name", f.name},
                                          {"type", f.type},
                                          {"default", f.default_value},
                                          {"unit", f.unit},
                                          {"range", f.range},
                                          {"doc", f.doc}});
  }
  return {{"type", e.type},
          {"summary", e.summary},
          {"source", e.source},
          {"fields", list}};
}

}  // namespace ortholab
