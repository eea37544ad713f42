#include "experiment/observation.h"

#include <cmath>

#include "core/error.h"
#include "core/random.h"

namespace ortholab {

uint64_t NormalRng::NextU64() { return SplitMix64(&state_); }

double NormalRng::Next() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  // Uniforms in (0, 1]: 53 random bits, never 0, so the log is finite.
  double u1 = ((NextU64() >> 11) + 1) * 0x1.0p-53;
  double u2 = ((NextU64() >> 11) + 1) * 0x1.0p-53;
  double r = std::sqrt(-2.0 * std::log(u1));
  spare_ = r * std::sin(2.0 * M_PI * u2);
  has_spare_ = true;
  return r * std::cos(2.0 * M_PI * u2);
}

SensorsSpec ParseSensors(JsonReader& r) {
  SensorsSpec s;
  ConfigReader::ReadNested(r, &s);
  return s;
}

Json SensorsToJson(const SensorsSpec& s) { return WriteConfig(s); }

void EraseDefaultSensorFields(const SensorsSpec& s, Json* sensors) {
  const HandEstimateCompensation paper;
  Json& derived = (*sensors)["derived"];
  for (size_t i = 0; i < s.derived.size(); ++i) {
    const DerivedSpec& ds = s.derived[i];
    if (ds.type != "hand_estimate") continue;
    if (ds.friction_compensation == paper.friction)
      derived[i].erase("friction_compensation");
    if (ds.inertia_compensation == paper.inertia)
      derived[i].erase("inertia_compensation");
  }
}

Observer::Observer(const SensorsSpec& spec, Plant& plant,
                   const std::string& file)
    : plant_(&plant),
      nsensordata_(plant.model()->nsensordata),
      rng_(static_cast<uint64_t>(spec.seed)) {
  for (size_t i = 0; i < spec.noise.size(); ++i) {
    std::string path = "sensors.noise." + std::to_string(i) + ".channel";
    const std::string& name = spec.noise[i].channel;
    int adr = plant.FindOrBindChannel(name);
    if (adr < 0)
      throw InputError(file, path, plant.MissingChannelMessage(name));
    bool joint = false;
    for (const JointChannel& c : plant.joint_channels()) joint |= c.adr == adr;
    if (adr >= nsensordata_ && !joint) {
      throw InputError(file, path,
                       "'" + name +
                           "' is a derived channel; noise goes on the sensor "
                           "or joint channels it is computed from");
    }
    if (spec.noise[i].std > 0) noise_.push_back({adr, spec.noise[i].std});
  }
  for (size_t i = 0; i < spec.derived.size(); ++i) {
    const DerivedSpec& ds = spec.derived[i];
    std::string path = "sensors.derived." + std::to_string(i);
    Derived d;
    d.norm = ds.type == "norm";
    if (ds.type == "sum" || ds.type == "norm") {
      for (size_t k = 0; k < ds.inputs.size(); ++k) {
        int adr = plant.FindOrBindChannel(ds.inputs[k]);
        if (adr < 0) {
          throw InputError(file, path + ".inputs." + std::to_string(k),
                           "no channel '" + ds.inputs[k] +
                               "' (derived channels may only use sensors, "
                               "joint channels qpos.J/qvel.J and earlier "
                               "derived channels)");
        }
        d.inputs.push_back(adr);
      }
      d.gains = ds.gains;
    } else if (ds.type == "hand_estimate") {
      const int site = mj_name2id(plant.model(), mjOBJ_SITE, ds.site.c_str());
      if (site < 0) {
        throw InputError(file, path + ".site",
                         "the model has no site '" + ds.site + "'");
      }
      d.hand = std::make_shared<HandForceEstimator>(
          plant.model(), site,
          HandEstimateCompensation{ds.friction_compensation,
                                   ds.inertia_compensation});
      d.component = ds.component == "x"   ? 0
                    : ds.component == "y" ? 1
                    : ds.component == "z" ? 2
                                          : -1;
    } else {
      d.tendon = mj_name2id(plant.model(), mjOBJ_TENDON, ds.tendon.c_str());
      if (d.tendon < 0) {
        throw InputError(file, path + ".tendon",
                         "the model has no tendon '" + ds.tendon + "'");
      }
    }
    try {
      d.adr = plant.AddDerivedChannel(ds.name);
    } catch (const InputError& e) {
      throw InputError(file, path + ".name", e.message());
    }
    derived_.push_back(d);
  }
}

void Observer::SampleJoints(const mjData* d) {
  const std::vector<JointChannel>& joints = plant_->joint_channels();
  joint_values_.resize(joints.size());
  for (size_t i = 0; i < joints.size(); ++i) {
    joint_values_[i] = joints[i].velocity ? d->qvel[joints[i].state_adr]
                                          : d->qpos[joints[i].state_adr];
  }
  for (Derived& c : derived_) {
    if (c.tendon < 0) continue;
    c.length_m = d->ten_length[c.tendon];
    c.velocity_mps = d->ten_velocity[c.tendon];
  }
}

void Observer::Observe(const mjModel* m, const mjData* d, double* obs) {
  // hand_estimate reads d itself: the state whose forces mj_step2 (or
  // mj_forward) computed, as the row's sensors.
  for (int i = 0; i < nsensordata_; ++i) obs[i] = d->sensordata[i];
  const std::vector<JointChannel>& joints = plant_->joint_channels();
  ORTHOLAB_CHECK(joint_values_.size() == joints.size(),
                 "Observer::Observe before SampleJoints saw every joint "
                 "channel");
  for (size_t i = 0; i < joints.size(); ++i)
    obs[joints[i].adr] = joint_values_[i];
  for (const Noise& n : noise_) obs[n.adr] += n.std * rng_.Next();
  for (const Derived& c : derived_) {
    double v = 0.0;
    if (c.hand) {
      const Eigen::Vector3d f = c.hand->Estimate(d);
      v = c.component < 0 ? f.norm() : f[c.component];
    } else if (c.tendon >= 0) {
      // The spring force MuJoCo applies (passive stiffness and damping),
      // with the sign of a tension: positive when the tendon is stretched.
      v = m->tendon_stiffness[c.tendon] *
              (c.length_m - m->tendon_lengthspring[c.tendon]) +
          m->tendon_damping[c.tendon] * c.velocity_mps;
    } else if (c.norm) {
      for (size_t k = 0; k < c.inputs.size(); ++k) {
        double x = c.gains[k] * obs[c.inputs[k]];
        v += x * x;
      }
      v = std::sqrt(v);
    } else {
      for (size_t k = 0; k < c.inputs.size(); ++k)
        v += c.gains[k] * obs[c.inputs[k]];
    }
    obs[c.adr] = v;
  }
}

namespace {

void BindNamedJointChannels(const Json& value, Plant* plant) {
  if (value.is_string()) {
    const std::string& s = value.get_ref<const std::string&>();
    if (s.rfind("qpos.", 0) == 0 || s.rfind("qvel.", 0) == 0)
      plant->FindOrBindChannel(s);
  } else if (value.is_structured()) {
    for (const Json& v : value) BindNamedJointChannels(v, plant);
  }
}

}  // namespace

void BindControllerChannels(const Json& controller, Plant* plant) {
  BindNamedJointChannels(controller, plant);
}

}  // namespace ortholab
