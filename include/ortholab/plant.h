// The plant as a controller sees it (PlantView), and loading MJCF models.
// The run loop's Plant, which owns one run's MuJoCo model/data pair and
// binds the channels, is internal (src/plant/plant.h).
#pragma once

#include <mujoco/mujoco.h>
#include <ortholab/export.h>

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
ORTHOLAB_API ModelPtr LoadModel(const std::string& mjcf_path);

// Loads an MJCF model from a string (tests use small inline models).
ORTHOLAB_API ModelPtr LoadModelFromString(const std::string& xml);

// What a controller may read of the plant it runs on (Reset receives it):
// the measured channels by index, with their names and a count; the time;
// the model as a read-only description; the MJCF file the model came from
// (for LoadControllerModel). The period comes in the controller's
// ControllerContext (ortholab/registry.h). The run loop binds every
// channel before the run in one fixed order, so lookups never change the
// view. Its state is private and only the run loop's Plant makes one: a
// plugin only calls these accessors, so the layout may change without
// breaking plugins.
class ORTHOLAB_API PlantView {
 public:
  PlantView(const PlantView&) = delete;
  PlantView& operator=(const PlantView&) = delete;

  // The plant's model: a read-only description (names, ranges, gears).
  const mjModel* model() const;
  // The simulated plant's exact state, which no real controller can read.
  // Controllers use it only knowingly (a ground-truth baseline, a feed-forward
  // documented as using the true state); grep for GroundTruth to find them.
  const mjData* GroundTruth() const;
  // Simulation time (0 in Reset).
  double time_s() const;

  // The MJCF file the model was loaded from ("" for an inline model).
  const std::string& mjcf_path() const;
  // The measured channels: sensordata scalars (a 1-D sensor by its name, a
  // 3-D sensor as NAME_x/_y/_z, others as NAME_0.._{dim-1}), then the
  // derived and joint channels (qpos.J, qvel.J of a hinge or slide joint J)
  // the run bound, in the order it bound them. An index is the channel's
  // place in Observation::channels().
  int channel_count() const;
  const std::string& channel_name(int index) const;
  // Index of a channel by name; -1 when there is none. A pure lookup: a
  // joint channel exists when the run bound it (the spec's controller,
  // sensors, metrics or limits name it).
  int FindChannel(const std::string& name) const;
  // Why FindChannel(name) is -1, in one line listing what there is (the
  // channels, or the joints for a qpos./qvel. name, or that the joint is a
  // ball or free joint).
  std::string MissingChannelMessage(const std::string& name) const;

  // Actuator id by name; -1 when there is none.
  int FindActuator(const std::string& name) const;
  std::vector<std::string> ActuatorNames() const;

 private:
  friend class Plant;  // the run loop's side (src/plant/plant.h)
  ORTHOLAB_HIDDEN PlantView(const mjModel* base, std::string mjcf_path);
  ORTHOLAB_HIDDEN ~PlantView();

  ModelPtr model_;
  DataPtr data_;
  std::vector<std::string> channel_names_;
  std::string mjcf_path_;
};

// MuJoCo's default warning handler prints to stdout (corrupting JSON output)
// and appends to MUJOCO_LOG.TXT in the current folder. The run loop reads the
// same warnings from mjData::warning and reports them as the run's status,
// so programs (the CLI, the tests) install this stateless no-op handler once
// at start-up; parallel runs are unaffected by it.
ORTHOLAB_API void SilenceMujocoWarnings();

// Name of an object, or "<type><id>" when it has none.
ORTHOLAB_API std::string ObjectName(const mjModel* m, mjtObj type, int id);

// "free", "ball", "slide" or "hinge" for an mjtJoint.
ORTHOLAB_API const char* JointTypeName(int type);

}  // namespace ortholab
