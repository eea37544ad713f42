// The run loop's side of the plant. PlantView (include/ortholab/plant.h) is
// what controllers read; Plant adds what the run loop does with it: the
// mutable model and data, and binding the channels, once, before the run.
#pragma once

#include <ortholab/plant.h>

#include <memory>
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
// so parallel runs never share mutable MuJoCo state. A PlantCache reuses
// one pair for the next run instead.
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
  friend class PlantCache;
  // The plant Plant(base, mjcf_path) makes, but for the data, which keeps
  // the last run's state: `base` (of this plant's model's sizes) copied
  // into the model, the channels the sensors'.
  void Reuse(const mjModel* base, std::string mjcf_path);

  std::vector<JointChannel> joint_channels_;
};

// mj_resetData(m, d), bit for bit, without clearing what no step since the
// last reset can have written of efc_AR and efc_AR_colind, the two
// njmax x njmax arrays that are most of an mjData's buffer (3 of
// spring_1dof's 3 MB): MuJoCo 2.2.2 writes them only in
// mj_projectConstraint, at entries below nefc^2, after mj_makeConstraint
// raised maxuse_efc to nefc; a reset zeroes maxuse_efc with everything
// else, so the entries from maxuse_efc^2 on still hold the last reset's
// zeros. Under another MuJoCo version it is mj_resetData.
void ResetData(const mjModel* m, mjData* d);

// Plants kept across the runs of one process or thread (a sweep's worker),
// so that a run neither allocates nor faults in a model and a data (3 MB of
// buffer and a 10 MB stack for spring_1dof) nor unmaps them after.
// Acquire returns a plant whose model is a byte-for-byte copy of `base`
// (copied again each time, so a run that changed its model, a timestep or
// an event, leaves nothing to the next), and whose data is the previous
// run's until the caller's ResetData (BindEnvironment's first step):
// MuJoCo 2.2.2's mj_resetData sets every field and buffer byte a fresh
// mj_makeData sets (the stack is scratch, written before it is read), so
// the run is the same bit for bit as on a new plant. A plant is reused for
// any base of the same sizes (the layout of both buffers), never while
// another run uses it: one run at a time.
class PlantCache {
 public:
  // The plants kept: the most recently used ones, of different sizes.
  static constexpr size_t kSlots = 2;
  // A plant for a run of `base` (`mjcf_path` its file); valid until the
  // next Acquire or the cache's end. Reset its data before reading it.
  Plant& Acquire(const mjModel* base, const std::string& mjcf_path);
  size_t size() const { return plants_.size(); }

 private:
  std::vector<std::unique_ptr<Plant>> plants_;  // most recent first
};

}  // namespace ortholab
