#include "experiment/contract.h"

#include <cmath>
#include <exception>
#include <functional>
#include <memory>
#include <optional>

#include "controllers/registry.h"
#include "core/error.h"
#include "experiment/observation.h"
#include "experiment/runner.h"
#include "plant/plant.h"

namespace ortholab {
namespace {

// Written past the end of the control and signal buffers; a controller that
// changes one wrote where it must not.
constexpr double kCanary = 12345.678;
constexpr int kCanaries = 4;

// No sensors, no actuators: nothing a controller names can bind.
constexpr char kEmptyMjcf[] =
    "<mujoco><worldbody><body><joint type='slide'/><geom size='.1'/></body>"
    "</worldbody></mujoco>";

// Builds a controller from `params` with the entry's own factory, as
// ParseControllerSpec does for a registered type (the registry owns "type"
// and "period_s").
std::shared_ptr<const ControllerConfig> Read(const ControllerEntry& entry,
                                             const Json& params) {
  JsonReader r(params, "example", "controller");
  r.Optional("type");
  r.Optional("period_s");
  return entry.read(r);
}

// A controller built from `params` as a spec's would be, running every
// timestep (period 0).
std::unique_ptr<Controller> Build(const ControllerEntry& entry,
                                  const Json& params) {
  return Read(entry, params)->Make(ControllerContext{});
}

std::string Describe(const std::exception& e) { return e.what(); }

// What one closed-loop rollout produced, and the first problem seen.
struct Rollout {
  std::vector<double> controls;  // steps x nu, flattened
  std::string error;             // Compute threw
  std::string non_finite;        // first non-finite control or signal
  std::string past_controls;     // first write past model->nu
  std::string past_signals;      // first write past signal_names().size()
};

// Steps the plant with the controller in the loop the way the run loop
// does: the controller sees the channels sampled after the previous step.
Rollout Roll(Controller& c, Plant& plant, Observer& observer,
             const std::vector<double>& reference) {
  Rollout out;
  const mjModel* m = plant.model();
  mjData* d = plant.data();
  const int nu = m->nu;
  const size_t n_signals = c.signal_names().size();
  std::vector<double> obs(observer.size(), 0.0);
  observer.SampleJoints(d);
  observer.Observe(m, d, obs.data());
  std::vector<double> ctrl(nu + kCanaries, 0.0);
  std::vector<double> signals(n_signals + kCanaries, 0.0);
  const double dt_s = m->opt.timestep;
  for (int k = 0; k < kContractSteps; ++k) {
    const std::string at = " at step " + std::to_string(k);
    mj_step1(m, d);
    observer.SampleJoints(d);
    for (int i = nu; i < nu + kCanaries; ++i) ctrl[i] = kCanary;
    Observation o{k * dt_s, obs.data(), observer.size(), m, d};
    try {
      c.Compute(o, reference, k == 0 ? 0.0 : dt_s, ctrl.data());
    } catch (const std::exception& e) {
      out.error = "Compute threw" + at + ": " + Describe(e);
      return out;
    }
    for (int i = nu; i < nu + kCanaries && out.past_controls.empty(); ++i) {
      if (ctrl[i] != kCanary) {
        out.past_controls = "wrote ctrl[" + std::to_string(i) +
                            "] with model->nu = " + std::to_string(nu) + at;
      }
    }
    for (int i = 0; i < nu; ++i) {
      if (!std::isfinite(ctrl[i]) && out.non_finite.empty())
        out.non_finite = "control " + std::to_string(i) + " is " +
                         std::to_string(ctrl[i]) + at;
      d->ctrl[i] = ctrl[i];
      out.controls.push_back(ctrl[i]);
    }
    for (size_t i = n_signals; i < signals.size(); ++i) signals[i] = kCanary;
    try {
      c.Signals(signals.data());
    } catch (const std::exception& e) {
      out.error = "Signals threw" + at + ": " + Describe(e);
      return out;
    }
    for (size_t i = n_signals; i < signals.size() && out.past_signals.empty();
         ++i) {
      if (signals[i] != kCanary) {
        out.past_signals = "Signals wrote value " + std::to_string(i) +
                           " with " + std::to_string(n_signals) +
                           " signal name(s)" + at;
      }
    }
    for (size_t i = 0; i < n_signals && out.non_finite.empty(); ++i) {
      if (!std::isfinite(signals[i]))
        out.non_finite = "signal " + c.signal_names()[i] + " is " +
                         std::to_string(signals[i]) + at;
    }
    FinishStep(m, d);
    observer.Observe(m, d, obs.data());
  }
  return out;
}

// Equal controls, a NaN equal to a NaN in the same place (the finite check
// reports it; Reset is judged on whether it repeats).
bool Same(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i] != b[i] && !(std::isnan(a[i]) && std::isnan(b[i]))) return false;
  }
  return true;
}

}  // namespace

std::vector<ContractResult> RunControllerContract(
    const ControllerEntry& entry) {
  // Every check, in this order; each starts as "not run" and is decided as
  // the test gets to it.
  enum Check {
    kBuilds,
    kRoundTrip,
    kUnknownKey,
    kBinds,
    kOutputSize,
    kFinite,
    kPastNu,
    kResetSame,
    kFreshSame,
    kMissing,
    kCount
  };
  std::vector<ContractResult> results = {
      {"builds from its example config", false, ""},
      {"config round trip (the written config parses to itself)", false, ""},
      {"rejects an unknown key", false, ""},
      {"binds to its example model", false, ""},
      {"output size (Signals writes signal_names().size() values)", false, ""},
      {"finite output", false, ""},
      {"no writes past the actuator count", false, ""},
      {"Reset gives the same output again", false, ""},
      {"a fresh controller agrees with a reset one", false, ""},
      {"missing names are InputErrors", false, ""}};
  auto set = [&](Check k, const std::string& failure) {
    results[k].ok = failure.empty();
    results[k].detail = failure;
  };
  auto not_run = [&](int from, const std::string& why) {
    for (int k = from; k < kCount; ++k) results[k].detail = "not run: " + why;
    return results;
  };
  // Runs `f`, turning any exception into the message it returns.
  auto attempt = [](const std::function<void()>& f) -> std::string {
    try {
      f();
      return "";
    } catch (const std::exception& e) {
      return Describe(e);
    }
  };

  // Config: build, round trip, unknown key.
  std::unique_ptr<Controller> c;
  std::string why = attempt([&] { c = Build(entry, entry.example_config); });
  const Json type = entry.example_config.value("type", Json(entry.type));
  if (why.empty() && type != Json(entry.type)) {
    why = "example_config has type " + type.dump() + ", the entry is '" +
          entry.type + "'";
  }
  set(kBuilds, why);
  if (!why.empty()) return not_run(kRoundTrip, "it does not build");
  set(kRoundTrip, attempt([&] {
        Json config = Read(entry, entry.example_config)->ToJson();
        Json again = config;
        again["type"] = entry.type;
        Json reread = Read(entry, again)->ToJson();
        if (reread != config) {
          throw std::runtime_error("wrote " + config.dump() + ", read back " +
                                   reread.dump());
        }
      }));
  {
    Json bad = entry.example_config;
    bad["no_such_parameter"] = 1.0;
    std::string failure;
    try {
      Build(entry, bad);
      failure = "accepted the key 'no_such_parameter' (call r.Finish())";
    } catch (const InputError&) {
    } catch (const std::exception& e) {
      failure = "threw a non-InputError: " + Describe(e);
    }
    set(kUnknownKey, failure);
  }

  // Closed loop on the example model.
  ModelPtr model;
  why = attempt([&] { model = LoadModelFromString(entry.example_mjcf); });
  if (!why.empty()) {
    set(kBinds, "the example model does not load: " + why);
    return not_run(kOutputSize, "no example model");
  }
  Plant plant(model.get());
  Observer observer(SensorsSpec{}, plant, "example");
  // The binding step: the joint channels the resolved config names
  // (defaults included; a config that does not write is the round trip's
  // failure).
  Json named = entry.example_config;
  try {
    named = Read(entry, entry.example_config)->ToJson();
  } catch (const std::exception&) {
  }
  BindControllerChannels(named, &plant);
  set(kBinds, attempt([&] { ResetController(*c, plant, ""); }));
  if (!results[kBinds].ok) return not_run(kOutputSize, "Reset failed");
  const int n_ref = c->reference_size();
  if (n_ref < 0) {
    set(kOutputSize, "reference_size() = " + std::to_string(n_ref));
    return not_run(kFinite, "no reference size");
  }
  const std::vector<double> reference(n_ref, 1.0);
  Rollout first = Roll(*c, plant, observer, reference);
  if (!first.error.empty()) {
    not_run(kOutputSize, first.error);
    set(kFinite, first.error);
    return results;
  }
  set(kOutputSize, first.past_signals);
  set(kFinite, first.non_finite);
  set(kPastNu, first.past_controls);

  // Reset, same start, same inputs: the same controls; a fresh one agrees.
  plant.Reset();
  why = attempt([&] { ResetController(*c, plant, ""); });
  Rollout second;
  if (why.empty()) second = Roll(*c, plant, observer, reference);
  if (why.empty()) why = second.error;
  if (why.empty() && !Same(second.controls, first.controls)) {
    why = "the controls differ after Reset";
    const int nu = model->nu;
    for (size_t i = 0; i < first.controls.size(); ++i) {
      if (!Same({first.controls[i]}, {second.controls[i]})) {
        why += " (first at step " + std::to_string(i / nu) + ", actuator " +
               std::to_string(i % nu) + ": " +
               std::to_string(first.controls[i]) + " then " +
               std::to_string(second.controls[i]) + ")";
        break;
      }
    }
  }
  set(kResetSame, why);
  plant.Reset();
  Rollout fresh;
  why = attempt([&] {
    std::unique_ptr<Controller> f = Build(entry, entry.example_config);
    ResetController(*f, plant, "");
    fresh = Roll(*f, plant, observer, reference);
  });
  if (why.empty()) why = fresh.error;
  if (why.empty() && !Same(fresh.controls, first.controls))
    why = "a fresh controller's controls differ from the first run's";
  set(kFreshSame, why);

  // Names the model lacks are bad input, never a crash or another error.
  {
    std::string failure, note;
    try {
      ModelPtr empty = LoadModelFromString(kEmptyMjcf);
      Plant bare(empty.get());
      ResetController(*Build(entry, entry.example_config), bare, "");
      note =
          "Reset binds no names (it succeeded on a model without sensors "
          "and actuators)";
    } catch (const InputError&) {
    } catch (const std::exception& e) {
      failure = "threw a non-InputError: " + Describe(e);
    }
    set(kMissing, failure);
    if (failure.empty()) results[kMissing].detail = note;
  }
  return results;
}

}  // namespace ortholab
