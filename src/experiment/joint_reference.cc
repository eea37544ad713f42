#include "experiment/joint_reference.h"

#include <cmath>
#include <cstdio>

#include "controllers/controller.h"
#include "core/error.h"
#include "core/text.h"
#include "experiment/spec.h"

namespace ortholab {
namespace {

std::string JointPath(size_t i, const char* kind) {
  return "joint_reference.joints." + std::to_string(i) + "." + kind;
}

// What a given reference is checked against: the derivative of order
// `order` of the reference `kind` below it.
struct Below {
  const SignalSpec* signal;
  const char* kind;
  int order;
};

// `given` (kind `kind`) against `below` at every check_step_s from 0 to
// duration_s, and at duration_s.
void CheckDerivative(const JointReference& j, size_t i, const SignalSpec& given,
                     const char* kind, const Below& below, double tolerance,
                     const char* tolerance_key, const JointReferenceSpec& spec,
                     double duration_s, const std::string& file) {
  const long n = static_cast<long>(std::floor(duration_s / spec.check_step_s));
  for (long k = 0; k <= n + 1; ++k) {
    const double t = k <= n ? k * spec.check_step_s : duration_s;
    const double want = EvaluateSignalDerivative(*below.signal, t, below.order);
    const double got = EvaluateSignal(given, t);
    if (std::fabs(got - want) <= tolerance) continue;
    char buf[640];
    std::snprintf(buf, sizeof(buf),
                  "ref.%s.%s is %.9g at t = %.6g s, but the %sderivative of "
                  "ref.%s.%s (%s) is %.9g there: expected them within "
                  "joint_reference.%s = %.6g; correct %s, or remove it to "
                  "have it derived",
                  kind, j.joint.c_str(), got, t,
                  below.order == 2 ? "second " : "", below.kind,
                  j.joint.c_str(), JointPath(i, below.kind).c_str(), want,
                  tolerance_key, tolerance, kind);
    throw InputError(file, JointPath(i, kind), buf);
  }
}

std::string JointList(const JointReferenceSpec& spec) {
  std::string out;
  for (const JointReference& j : spec.joints)
    out += (out.empty() ? "" : ", ") + j.joint;
  return out.empty() ? "none" : out;
}

}  // namespace

void JointReferenceSpec::Validate(JsonReader& r) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    for (size_t k = 0; k < i; ++k) {
      if (joints[k].joint == joints[i].joint)
        r.Fail("joints." + std::to_string(i) + ".joint",
               "joint " + QuoteForMessage(joints[i].joint) +
                   " already has a reference (joints." + std::to_string(k) +
                   ")");
    }
  }
}

void ResolveJointReference(JointReferenceSpec& spec, double duration_s,
                           const std::string& spec_dir,
                           const std::string& file) {
  for (size_t i = 0; i < spec.joints.size(); ++i) {
    JointReference& j = spec.joints[i];
    ResolveSignal(j.q, spec_dir, file, JointPath(i, "q"));
    if (j.qd) ResolveSignal(*j.qd, spec_dir, file, JointPath(i, "qd"));
    if (j.qdd) ResolveSignal(*j.qdd, spec_dir, file, JointPath(i, "qdd"));
  }
  for (size_t i = 0; i < spec.joints.size(); ++i) {
    const JointReference& j = spec.joints[i];
    if (j.qd) {
      CheckDerivative(j, i, *j.qd, "qd", {&j.q, "q", 1}, spec.qd_tolerance,
                      "qd_tolerance", spec, duration_s, file);
    }
    // qdd against the rate of the velocity reference, given or derived.
    if (j.qdd) {
      const Below below = j.qd ? Below{&*j.qd, "qd", 1} : Below{&j.q, "q", 2};
      CheckDerivative(j, i, *j.qdd, "qdd", below, spec.qdd_tolerance,
                      "qdd_tolerance", spec, duration_s, file);
    }
  }
}

std::optional<ReferenceChannel> JointReferenceChannel(
    const JointReferenceSpec& spec, const std::string& name) {
  const size_t dot = name.find('.');
  if (dot == std::string::npos) return std::nullopt;
  const std::string kind = name.substr(0, dot), joint = name.substr(dot + 1);
  for (const JointReference& j : spec.joints) {
    if (j.joint != joint) continue;
    ReferenceChannel c;
    c.column = "ref." + name;
    if (kind == "q") {
      c.signal = &j.q;
    } else if (kind == "qd") {
      c.signal = j.qd ? &*j.qd : &j.q;
      c.order = j.qd ? 0 : 1;
    } else if (kind == "qdd") {
      c.signal = j.qdd ? &*j.qdd : j.qd ? &*j.qd : &j.q;
      c.order = j.qdd ? 0 : j.qd ? 1 : 2;
    } else {
      return std::nullopt;
    }
    return c;
  }
  return std::nullopt;
}

std::vector<ReferenceChannel> JointReferenceChannels(
    const JointReferenceSpec& spec, const std::vector<std::string>& wanted,
    const mjModel* m, const std::string& file) {
  for (size_t i = 0; i < spec.joints.size(); ++i) {
    const std::string& name = spec.joints[i].joint;
    const int id = mj_name2id(m, mjOBJ_JOINT, name.c_str());
    if (id >= 0 &&
        (m->jnt_type[id] == mjJNT_HINGE || m->jnt_type[id] == mjJNT_SLIDE))
      continue;
    std::string joints;
    for (int k = 0; k < m->njnt; ++k) {
      if (m->jnt_type[k] != mjJNT_HINGE && m->jnt_type[k] != mjJNT_SLIDE)
        continue;
      const char* n = mj_id2name(m, mjOBJ_JOINT, k);
      joints += (joints.empty() ? "" : ", ") + std::string(n ? n : "?");
    }
    throw InputError(
        file, JointPath(i, "joint"),
        "expected a hinge or slide joint of the model (" +
            (joints.empty() ? std::string("it has none") : joints) + "), got " +
            QuoteForMessage(name));
  }
  std::vector<ReferenceChannel> out;
  for (const std::string& name : wanted) {
    std::optional<ReferenceChannel> c = JointReferenceChannel(spec, name);
    if (!c) {
      const size_t dot = name.find('.');
      throw InputError(
          file, "joint_reference.joints",
          "the controller takes ref." + name +
              ": expected an entry for joint " +
              QuoteForMessage(dot == std::string::npos ? name
                                                       : name.substr(dot + 1)) +
              " (joints given: " + JointList(spec) + ")");
    }
    out.push_back(*c);
  }
  auto have = [&](const std::string& column) {
    for (const ReferenceChannel& c : out) {
      if (c.column == column) return true;
    }
    return false;
  };
  for (const JointReference& j : spec.joints) {
    std::vector<std::string> kinds = {"q", "qd"};
    if (j.qdd) kinds.push_back("qdd");
    for (const std::string& kind : kinds) {
      if (!have("ref." + kind + "." + j.joint))
        out.push_back(*JointReferenceChannel(spec, kind + "." + j.joint));
    }
  }
  return out;
}

std::vector<ReferenceChannel> PositionalChannels(const ExperimentSpec& spec) {
  std::vector<ReferenceChannel> out;
  const size_t n = spec.reference.size();
  for (size_t i = 0; i < n; ++i) {
    out.push_back(
        {n == 1 ? "ref" : "ref_" + std::to_string(i), &spec.reference[i], 0});
  }
  return out;
}

std::vector<ReferenceChannel> RunReferences(const ExperimentSpec& spec,
                                            const Controller& controller,
                                            const mjModel* m) {
  const int wanted = controller.reference_size();
  if (!spec.joint_reference) {
    if (wanted != static_cast<int>(spec.reference.size())) {
      throw InputError(spec.file, "reference",
                       "controller '" + spec.controller.type + "' expects " +
                           std::to_string(wanted) +
                           " reference signal(s), got " +
                           std::to_string(spec.reference.size()));
    }
    return PositionalChannels(spec);
  }
  const std::vector<std::string> names = controller.reference_names();
  if (wanted > 0 && static_cast<int>(names.size()) != wanted) {
    throw InputError(spec.file, "joint_reference",
                     "controller '" + spec.controller.type + "' takes " +
                         std::to_string(wanted) +
                         " positional reference signal(s), not references by "
                         "joint: give them as `reference`");
  }
  return JointReferenceChannels(*spec.joint_reference, names, m, spec.file);
}

}  // namespace ortholab
