// A Plant owns one MuJoCo model/data pair for one run. The model is this
// run's own copy (environment events change it), loaded once per file and
// copied per run, so parallel runs never share mutable MuJoCo state.
// Controllers see a const Plant in Reset: names to bind (channels,
// actuators), the model as a read-only description, and the MJCF file a
// model-based controller loads its own prediction model from.
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <string>
#include <vector>

namespace ortholab {

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Loads an MJCF file. Throws InputError(file, "", MuJoCo's message) on failure.
ModelPtr LoadModel(const std::string& mjcf_path);

// Loads an MJCF model from a string (tests use small inline models).
ModelPtr LoadModelFromString(const std::string& xml);

// One scalar of sensordata, named like a trace column: a 1-D sensor by its
// name, a 3-D sensor as NAME_x/_y/_z, others as NAME_0.._{dim-1}.
struct SensorChannel {
  std::string name;
  int sensor_id = -1;  // -1 for a derived or joint channel
  int adr = -1;        // index into the observation vector
};

// A hinge or slide joint's position or velocity read without a sensor:
// channel "qpos.JOINT" or "qvel.JOINT". Noise-free unless the spec's
// sensors.noise names it.
struct JointChannel {
  int adr = -1;  // index into the observation vector
  int joint_id = -1;
  bool velocity = false;  // qvel.JOINT (else qpos.JOINT)
  int state_adr = -1;     // into mjData::qvel (velocity) or mjData::qpos
};

class Plant {
 public:
  // Copies `base` (which may then be shared read-only by other runs).
  explicit Plant(const mjModel* base);
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  mjModel* model() { return model_.get(); }
  // The plant's model: a read-only description (names, ranges, gears).
  const mjModel* model() const { return model_.get(); }
  // The simulation's state, for the run loop.
  mjData* data() { return data_.get(); }
  // The simulated plant's exact state, which no real controller can read.
  // Controllers use it only knowingly (a ground-truth baseline, a feed-forward
  // documented as using the true state); grep for GroundTruth to find them.
  const mjData* GroundTruth() const { return data_.get(); }

  // The MJCF file the model was loaded from ("" for an inline model).
  const std::string& mjcf_path() const { return mjcf_path_; }
  void set_mjcf_path(std::string path) { mjcf_path_ = std::move(path); }

  // The controller's period: the timestep unless controller.period_s is set
  // (the run loop sets it before Reset), so Reset can check gains whose
  // stability depends on it.
  double control_period_s() const {
    return control_period_s_ > 0 ? control_period_s_ : model_->opt.timestep;
  }
  void set_control_period_s(double period_s) { control_period_s_ = period_s; }

  // Index of a channel in the observation vector (sensordata first, then
  // derived and joint channels in the order they were added); -1 when there
  // is none. "qpos.J" and "qvel.J" of a hinge or slide joint J exist on
  // demand: the first lookup appends the joint channel to the list (so runs
  // that never ask for one keep their channels), which is why the list is
  // mutable behind this const method. A Plant belongs to one run on one
  // thread.
  int FindChannel(const std::string& name) const;
  // Why FindChannel(name) is -1, in one line listing what there is (the
  // channels, or the joints for a qpos./qvel. name, or that the joint is a
  // ball or free joint).
  std::string MissingChannelMessage(const std::string& name) const;
  // The on-demand joint channels added so far; the run loop fills them.
  const std::vector<JointChannel>& joint_channels() const {
    return joint_channels_;
  }
  // Registers a channel computed outside MuJoCo (a sum of load cells, a
  // spring's force); returns its index. Throws InputError on a name clash.
  int AddDerivedChannel(const std::string& name);
  // Sensor scalars plus derived and joint channels.
  int channel_count() const { return static_cast<int>(channels_.size()); }
  const std::vector<SensorChannel>& channels() const { return channels_; }
  // Actuator id by name; -1 when there is none.
  int FindActuator(const std::string& name) const;
  std::vector<std::string> ActuatorNames() const;

  // mj_resetData then mj_forward, so sensors hold valid values at t = 0.
  void Reset();

 private:
  int FindExisting(const std::string& name) const;

  ModelPtr model_;
  DataPtr data_;
  // Mutable: FindChannel appends joint channels on demand.
  mutable std::vector<SensorChannel> channels_;
  mutable std::vector<JointChannel> joint_channels_;
  std::string mjcf_path_;
  double control_period_s_ = 0.0;  // 0: the timestep
};

// MuJoCo's default warning handler prints to stdout (corrupting JSON output)
// and appends to MUJOCO_LOG.TXT in the current folder. The run loop reads the
// same warnings from mjData::warning and reports them as the run's status,
// so programs (the CLI, the tests) install this stateless no-op handler once
// at start-up; parallel runs are unaffected by it.
void SilenceMujocoWarnings();

// Name of an object, or "<type><id>" when it has none.
std::string ObjectName(const mjModel* m, mjtObj type, int id);

// "free", "ball", "slide" or "hinge" for an mjtJoint.
const char* JointTypeName(int type);

}  // namespace ortholab
