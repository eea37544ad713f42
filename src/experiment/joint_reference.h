// References by joint (the spec's joint_reference): a position signal per
// joint, with its velocity and acceleration references derived from it
// (EvaluateSignalDerivative) unless given, and a given one checked against
// the derivative. A run feeds them to a controller that names its
// reference entries (Controller::reference_names) and logs them as
// ref.q.<joint>, ref.qd.<joint> and ref.qdd.<joint>.
#pragma once

#include <mujoco/mujoco.h>

#include <optional>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "experiment/signal.h"

namespace ortholab {

class Controller;
struct ExperimentSpec;

struct JointReference {
  std::string joint;              // the model's joint name
  SignalSpec q;                   // position
  std::optional<SignalSpec> qd;   // velocity (null: dq/dt)
  std::optional<SignalSpec> qdd;  // acceleration (null: the rate of qd)

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(joint),
             FieldMeta{"", "the model's joint name"}.Require());
    a->Visit(ORTHOLAB_NVP(q), FieldMeta{"", "position reference"}.Require());
    a->Visit(ORTHOLAB_NVP(qd),
             {"", "velocity reference (null: derived from q, else checked)"});
    a->Visit(ORTHOLAB_NVP(qdd),
             {"", "acceleration reference (null: derived, else checked)"});
  }
};

struct JointReferenceSpec {
  std::vector<JointReference> joints;
  // A given qd (qdd) may differ from the derivative of q (qd) by this much,
  // at every check_step_s from 0 to the run's duration.
  double qd_tolerance = 1e-3;
  double qdd_tolerance = 1e-2;
  double check_step_s = 1e-3;

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(joints),
             FieldMeta{"", "one entry per joint"}.Require());
    a->Visit(ORTHOLAB_NVP(qd_tolerance),
             {"1/s", "largest |qd - dq/dt| of a given qd (joint units)",
              Range::Positive()});
    a->Visit(ORTHOLAB_NVP(qdd_tolerance),
             {"1/s^2", "largest |qdd - d(qd)/dt| of a given qdd (joint units)",
              Range::Positive()});
    a->Visit(ORTHOLAB_NVP(check_step_s),
             {"s", "time between the checked samples", Range::Positive()});
  }
  // Joints named once each.
  void Validate(JsonReader& r) const;
};

// Resolves the signals (csv files, splines) and checks each given qd and
// qdd against the derivative of the signal below it over [0, duration_s]:
// InputError(file, joint_reference.joints.<i>.qd, ...) naming both
// references, the time, both values and the tolerance.
void ResolveJointReference(JointReferenceSpec& spec, double duration_s,
                           const std::string& spec_dir,
                           const std::string& file);

// One reference entry of a run: a trace column and how it is evaluated.
struct ReferenceChannel {
  std::string column;  // "ref", "ref_<i>" or "ref.<kind>.<joint>"
  const SignalSpec* signal = nullptr;
  int order = 0;  // the derivative of `signal` taken
  double At(double t_s) const {
    return order == 0 ? EvaluateSignal(*signal, t_s)
                      : EvaluateSignalDerivative(*signal, t_s, order);
  }
};

// The joint reference's channel `name` ("q.j2", "qd.j2", "qdd.j2"), or
// nullopt when `spec` has no such joint or kind.
std::optional<ReferenceChannel> JointReferenceChannel(
    const JointReferenceSpec& spec, const std::string& name);

// The run's reference channels: first the `wanted` ones in order (the
// controller's reference_names()), then q and qd of every joint (and a
// given qdd) not among them. InputError(file, joint_reference..., ...) for a
// wanted name `spec` cannot fill or a joint the model lacks.
std::vector<ReferenceChannel> JointReferenceChannels(
    const JointReferenceSpec& spec, const std::vector<std::string>& wanted,
    const mjModel* m, const std::string& file);

// The spec's positional references as channels (ref, or ref_0, ref_1, ...).
std::vector<ReferenceChannel> PositionalChannels(const ExperimentSpec& spec);

// The run's references: the controller's entries first (its
// reference_size()), positional or filled by joint name (joint_reference,
// Controller::reference_names), then the other joint references logged.
// InputError when the spec gives another number of positional references,
// or joint references a controller does not name, or misses one it needs.
std::vector<ReferenceChannel> RunReferences(const ExperimentSpec& spec,
                                            const Controller& controller,
                                            const mjModel* m);

}  // namespace ortholab
