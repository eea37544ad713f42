// The controller contract, in the shape of mujoco_mpc's Policy: Reset binds
// to a plant and clears state; Compute turns an observation and a reference
// into a control. The run loop calls it (never mjcb_control), so runs on
// different threads share nothing. Writing one: docs/extending.md.
#pragma once

#include <mujoco/mujoco.h>
#include <ortholab/json_reader.h>
#include <ortholab/plant.h>

#include <string>
#include <vector>

namespace ortholab {

// What a controller sees at one control step; the run loop makes it.
class Observation {
 public:
  Observation(double time_s, const double* channels, int channel_count,
              const mjModel* model, const mjData* ground_truth)
      : time_s_(time_s),
        channels_(channels),
        channel_count_(channel_count),
        model_(model),
        ground_truth_(ground_truth) {}

  // Simulation time of this control step.
  double time_s() const { return time_s_; }
  // The measured channels (sensordata with noise, then derived and joint
  // channels, one timestep old): channel_count() values, indexed as
  // PlantView::FindChannel found them in Reset.
  const double* channels() const { return channels_; }
  int channel_count() const { return channel_count_; }
  double channel(int index) const { return channels_[index]; }
  // The plant's model as a read-only description (names, ranges, gears).
  // Model-based controllers predict with a model of their own
  // (LoadControllerModel in ortholab/binding.h), not with this one.
  const mjModel* model() const { return model_; }
  // The simulated plant's exact current state, which no real controller can
  // read. Use it only knowingly and say so in the controller's docs; grep for
  // GroundTruth to find every use.
  const mjData* GroundTruth() const { return ground_truth_; }

 private:
  double time_s_;
  const double* channels_;
  int channel_count_;
  const mjModel* model_;
  const mjData* ground_truth_;
};

class Controller {
 public:
  virtual ~Controller() = default;

  // Resolves channel and actuator names against `plant` and clears all
  // state.
  // Throws InputError naming the spec field when a name is missing, with a
  // path relative to the controller's spec object ("joints.1"), which the
  // run puts under "controller."; a path starting with '/' names a field
  // from the spec's root ("/timestep"). A path that already starts with
  // "controller." is kept as it is. Called before every run; a Reset
  // controller behaves like a fresh one.
  virtual void Reset(const PlantView& plant) = 0;

  // Writes model->nu controls into `ctrl`, which holds the previous control
  // on entry (a controller may leave actuators it does not drive). `reference`
  // has reference_size() entries. dt_s is the time since the last call (the
  // control period; 0 on the first call after Reset). A controller that
  // throws ends the run with status `error`.
  virtual void Compute(const Observation& obs,
                       const std::vector<double>& reference, double dt_s,
                       double* ctrl) = 0;

  // Number of reference channels expected (the spec's `reference` list).
  virtual int reference_size() const { return 1; }

  // What each reference entry is, when they are joint references:
  // "q.<joint>", "qd.<joint>" or "qdd.<joint>" (joints by the model's
  // names), reference_size() names. The spec's joint_reference then fills
  // them by name, deriving qd and qdd from q where the spec gives none.
  // Empty: the entries are positional only (the spec's `reference`).
  virtual std::vector<std::string> reference_names() const { return {}; }

  // Internal signals worth logging (estimates, filter states), by name;
  // Signals writes signal_names().size() values.
  virtual std::vector<std::string> signal_names() const { return {}; }
  virtual void Signals(double* /*out*/) const {}
};

}  // namespace ortholab
