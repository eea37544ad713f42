// `ortholab linearize`: runs an experiment up to a time and prints the
// Stirling linearisation (paper B eq. 4-8) of the plant's step there as JSON
// (docs/linearize.md).
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/commands.h"
#include "core/error.h"
#include "core/files.h"
#include "core/text.h"
#include "experiment/runner.h"
#include "model/linearize.h"

namespace ortholab {
namespace {

// Thrown from the step hook once the state is captured: ends the run early.
struct StopRun {};

std::string Names(const mjModel* m, mjtObj type, int count,
                  bool (*keep)(const mjModel*, int) = nullptr) {
  std::string s;
  for (int i = 0; i < count; ++i) {
    if (keep && !keep(m, i)) continue;
    s += (s.empty() ? "" : ", ") + ObjectName(m, type, i);
  }
  return s.empty() ? "none" : s;
}

bool IsScalarJoint(const mjModel* m, int j) {
  return m->jnt_type[j] == mjJNT_HINGE || m->jnt_type[j] == mjJNT_SLIDE;
}

Json MatrixJson(const Eigen::MatrixXd& a) {
  Json rows = Json::array();
  for (int r = 0; r < a.rows(); ++r) {
    Json row = Json::array();
    for (int c = 0; c < a.cols(); ++c) row.push_back(a(r, c));
    rows.push_back(row);
  }
  return rows;
}

Json VectorJson(const Eigen::VectorXd& v) {
  Json out = Json::array();
  for (int i = 0; i < v.size(); ++i) out.push_back(v(i));
  return out;
}

}  // namespace

int RunLinearize(const LinearizeOptions& o) {
  ExperimentSpec spec = LoadExperiment(o.experiment, o.sets);
  ModelPtr model = LoadExperimentModel(spec);
  const mjModel* m = model.get();
  const double dt_s = spec.timestep_s ? *spec.timestep_s : m->opt.timestep;

  if (!(std::isfinite(o.t_s) && o.t_s >= 0 && o.t_s <= spec.duration_s)) {
    throw InputError("--t", "",
                     "expected a time in [0, " +
                         FormatNumber(spec.duration_s, kMessageDigits) +
                         "] s (the experiment's duration), got " +
                         FormatNumber(o.t_s, kMessageDigits));
  }
  if (!(std::isfinite(o.k_s) && o.k_s > 0 && o.k_s < 1)) {
    throw InputError("--k-s", "",
                     "expected a number in (0, 1), got " +
                         FormatNumber(o.k_s, kMessageDigits));
  }

  StirlingConfig stirling{o.k_s};
  if (!ParseDifferenceScheme(o.scheme, &stirling.scheme)) {
    throw InputError("--scheme", "",
                     "expected central or forward, got '" + o.scheme + "'");
  }

  // Joints: the option, else the controller's own `joints`, else every
  // hinge/slide joint that has a motor. Errors name where the list came from.
  std::vector<std::string> joint_names = o.joints;
  std::string joints_file = "--joints", joints_path;
  const Json config = spec.controller.ConfigJson();
  if (joint_names.empty() && config.is_object() && config.contains("joints")) {
    joints_file = spec.file;
    joints_path = "controller.joints";
    for (const Json& j : config["joints"]) {
      if (!j.is_string())
        throw InputError(joints_file, joints_path,
                         "expected joint names, got " + DescribeJson(j));
      joint_names.push_back(j.get<std::string>());
    }
  }
  std::vector<int> joint_ids, actuator_ids;
  if (joint_names.empty()) {
    for (int j = 0; j < m->njnt; ++j) {
      if (IsScalarJoint(m, j) && FindJointMotor(m, j) >= 0) {
        joint_ids.push_back(j);
        joint_names.push_back(ObjectName(m, mjOBJ_JOINT, j));
      }
    }
    if (joint_ids.empty()) {
      throw InputError(spec.file, "model",
                       "expected a hinge or slide joint with a motor "
                       "(gear 1, tau = ctrl) to linearise, got none");
    }
  } else {
    for (const std::string& name : joint_names) {
      const int j = mj_name2id(m, mjOBJ_JOINT, name.c_str());
      if (j < 0) {
        throw InputError(joints_file, joints_path,
                         "no joint '" + name + "' in the model (joints: " +
                             Names(m, mjOBJ_JOINT, m->njnt) + ")");
      }
      if (!IsScalarJoint(m, j)) {
        throw InputError(
            joints_file, joints_path,
            "joint '" + name + "': expected a hinge or slide joint (1 dof)");
      }
      joint_ids.push_back(j);
    }
  }
  std::vector<std::string> actuator_names;
  for (size_t i = 0; i < joint_ids.size(); ++i) {
    const int a = FindJointMotor(m, joint_ids[i]);
    if (a < 0) {
      throw InputError(joints_file, joints_path,
                       "joint '" + joint_names[i] +
                           "' has no motor: expected a gear-1 joint motor "
                           "(tau = ctrl); motors: " +
                           Names(m, mjOBJ_ACTUATOR, m->nu, IsJointMotor));
    }
    actuator_ids.push_back(a);
    actuator_names.push_back(ObjectName(m, mjOBJ_ACTUATOR, a));
  }

  // Output: the site's position on the chosen axes.
  int site_id = -1;
  std::string site_name = o.site;
  if (!site_name.empty()) {
    site_id = mj_name2id(m, mjOBJ_SITE, site_name.c_str());
    if (site_id < 0) {
      throw InputError("--site", "",
                       "no site '" + site_name + "' in the model (sites: " +
                           Names(m, mjOBJ_SITE, m->nsite) + ")");
    }
  } else if ((site_id = mj_name2id(m, mjOBJ_SITE, "ee")) >= 0) {
    site_name = "ee";
  }
  std::vector<std::string> axis_names = o.axes;
  if (axis_names.empty() && site_id >= 0) axis_names = {"x", "y"};
  if (!axis_names.empty() && site_id < 0) {
    throw InputError("--axes", "",
                     "expected a site for the output axes (the model has no "
                     "site 'ee'; give --site)");
  }
  std::vector<int> axes;
  for (const std::string& a : axis_names) {
    if (a != "x" && a != "y" && a != "z") {
      throw InputError("--axes", "", "expected x, y or z, got '" + a + "'");
    }
    axes.push_back(a[0] - 'x');
  }
  try {
    StirlingLinearizer check(m, joint_ids, actuator_ids, site_id, axes,
                             stirling);
  } catch (const LinearizerArgumentError& e) {
    // The output's arguments come from --site/--axes; the joints' from
    // where the joint list came from.
    if (e.argument() == "axes" || e.argument() == "site_id") {
      throw InputError(e.argument() == "axes" ? "--axes" : "--site", "",
                       e.what());
    }
    throw InputError(joints_file, joints_path, e.what());
  }

  // Run to the first step whose state is at or after t; linearise there on
  // the run's own model (environment settings and timestep applied).
  Json result;
  bool captured = false;
  const double t_reached = o.t_s - 1e-6 * dt_s;  // absorbs time's roundoff
  StepHook hook = [&](const mjModel* run_m, mjData* d, long, const auto&,
                      const double*, bool failed) {
    if (failed || d->time < t_reached) return;
    StirlingLinearizer lin(run_m, joint_ids, actuator_ids, site_id, axes,
                           stirling);
    Eigen::VectorXd tau(actuator_ids.size());
    for (size_t i = 0; i < actuator_ids.size(); ++i)
      tau(i) = d->ctrl[actuator_ids[i]];
    const LinearModel& lm = lin.Linearize(d, tau);
    result = {{"experiment", spec.name},
              {"t_s", d->time},
              {"joints", joint_names},
              {"actuators", actuator_names},
              {"site", site_id >= 0 ? Json(site_name) : Json(nullptr)},
              {"axes", axis_names},
              {"k_s", o.k_s},
              {"scheme", DifferenceSchemeName(stirling.scheme)},
              {"dt_s", run_m->opt.timestep},
              {"A", MatrixJson(lm.A)},
              {"B", MatrixJson(lm.B)},
              {"C", MatrixJson(lm.C)},
              {"w", VectorJson(lm.w)},
              {"w_o", VectorJson(lm.w_o)},
              {"tau", VectorJson(tau)},
              {"xi", VectorJson(lin.operating_point())},
              {"xi_next", VectorJson(lin.nominal_next())},
              {"P", VectorJson(lin.nominal_output())}};
    captured = true;
    throw StopRun{};
  };
  RunOutput out;
  try {
    out = RunExperiment(spec, model.get(), hook);
  } catch (const StopRun&) {
  }
  if (!captured) {
    std::fprintf(stderr,
                 "%s: %s%s%s before reaching --t %s s; nothing linearised\n",
                 spec.name.c_str(), RunStatusName(out.status),
                 out.message.empty() ? "" : ": ", out.message.c_str(),
                 FormatNumber(o.t_s, kMessageDigits).c_str());
    return kExitRunNotOk;
  }
  std::printf("%s", DumpJson(result).c_str());
  return kExitOk;
}

}  // namespace ortholab
