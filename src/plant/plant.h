// The run loop's side of the plant. PlantView (include/ortholab/plant.h) is
// what controllers read; Plant adds what the run loop does with it: the
// mutable model and data, and binding the channels, once, before the run.
#pragma once

#include <ortholab/plant.h>

#include <string>
#include <vector>

namespace ortholab {

// A hinge or slide joint's position or velocity read without a sensor:
// channel "qpos.JOINT" or "qvel.JOINT". Noise-free unless the spec's
// sensors.noise names it.
struct JointChannel {
  int adr = -1;  // index into the observation vector
  int joint_id = -1;
  bool velocity = false;  // qvel.JOINT (else qpos.JOINT)
  int state_adr = -1;     // into mjData::qvel (velocity) or mjData::qpos
};

// One MuJoCo model/data pair for one run. The model is this run's own copy
// (environment events change it), loaded once per file and copied per run,
// so parallel runs never share mutable MuJoCo state.
class Plant : public PlantView {
 public:
  // Copies `base` (which may then be shared read-only by other runs).
  // `mjcf_path`: the file it came from ("" for an inline model).
  explicit Plant(const mjModel* base, std::string mjcf_path = "");

  using PlantView::model;
  mjModel* model() { return model_.get(); }
  // The simulation's state, for the run loop.
  mjData* data() { return data_.get(); }

  // Binding, before the run: the caller adds channels in a fixed order
  // (the run loop: sensors' noise and derived channels, then the joint
  // channels the controller, metrics and limits name), so the order never
  // depends on who looks a channel up when.
  //
  // Registers a channel computed outside MuJoCo (a sum of load cells, a
  // spring's force); returns its index. Throws InputError on a name clash.
  int AddDerivedChannel(const std::string& name);
  // The index of `name`, binding "qpos.J"/"qvel.J" of a hinge or slide
  // joint J at the end when it is not bound yet; -1 when there is no such
  // channel.
  int FindOrBindChannel(const std::string& name);
  // The joint channels bound so far; the run loop fills them.
  const std::vector<JointChannel>& joint_channels() const {
    return joint_channels_;
  }

  // mj_resetData then mj_forward, so sensors hold valid values at t = 0.
  void Reset();

 private:
  std::vector<JointChannel> joint_channels_;
};

}  // namespace ortholab
