// Small MJCF models shared by tests: a serial arm written from its links'
// numbers, so a test states what is particular to its arm (lengths, masses,
// joints, actuators, sensors) and not the XML around it. A test about a
// model itself (inspect_test) keeps its model inline.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace ortholab::testing {

// One link of a serial arm: body "l<i>" holding the joint `joint` (name and
// any attributes, as MJCF) and a capsule from its origin along x; the next
// link starts at the capsule's end. `tip` (MJCF: sites, a tool body) goes
// inside the body after the capsule.
struct ArmLink {
  std::string joint;
  double length_m;
  double mass_kg;
  double radius_m = 0.03;
  std::string tip = "";
};

// A number as MJCF reads it back to the same double.
inline std::string MjcfNumber(double x) {
  char s[32];
  for (int digits = 15; digits <= 17; ++digits) {
    std::snprintf(s, sizeof s, "%.*g", digits, x);
    if (std::strtod(s, nullptr) == x) break;
  }
  return s;
}

// `<mujoco>`: `head` (compiler, option, default), the arm's links nested in
// the worldbody followed by `world`, then `rest` (actuator and sensor
// sections).
inline std::string ArmMjcf(const std::string& head,
                           const std::vector<ArmLink>& links,
                           const std::string& rest,
                           const std::string& world = "") {
  std::string xml = "<mujoco>\n" + head + "\n<worldbody>\n";
  double at_m = 0.0;
  for (size_t i = 0; i < links.size(); ++i) {
    const ArmLink& l = links[i];
    const std::string length = MjcfNumber(l.length_m);
    xml += "<body name=\"l" + std::to_string(i + 1) + "\"" +
           (i == 0 ? "" : " pos=\"" + MjcfNumber(at_m) + " 0 0\"") + ">\n";
    xml += "<joint " + l.joint + "/>\n";
    xml += "<geom type=\"capsule\" fromto=\"0 0 0 " + length +
           " 0 0\" size=\"" + MjcfNumber(l.radius_m) + "\" mass=\"" +
           MjcfNumber(l.mass_kg) + "\"/>\n" + l.tip + "\n";
    at_m = l.length_m;
  }
  for (size_t i = 0; i < links.size(); ++i) xml += "</body>\n";
  return xml + world + "\n</worldbody>\n" + rest + "\n</mujoco>\n";
}

// `<TAG name="NAME" joint="JOINT" ATTRS/>` for each {NAME, JOINT, ATTRS}:
// joint actuators and joint sensors.
struct JointElement {
  std::string name, joint, attrs = "";
};
inline std::string JointElements(const std::string& tag,
                                 const std::vector<JointElement>& rows) {
  std::string xml;
  for (const JointElement& r : rows) {
    xml += "<" + tag + " name=\"" + r.name + "\" joint=\"" + r.joint + "\" " +
           r.attrs + "/>\n";
  }
  return xml;
}

// An `<actuator>` or `<sensor>` section holding `body`.
inline std::string Section(const std::string& tag, const std::string& body) {
  return "<" + tag + ">\n" + body + "</" + tag + ">\n";
}

// An experiment of fixed impedance (md 1, bd 100, kd 800, x_d 0) on
// kSpringExampleMjcf saved as spring.xml, holding 40 N, scored on the force:
// the fit and front tests' plant.
inline std::string SpringImpedanceSpec(const std::string& name,
                                       const std::string& duration_s) {
  return R"({"name": ")" + name + R"(", "model": "spring.xml", "duration": )" +
         duration_s + R"(,
  "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800,
                 "x_d_m": 0.0},
  "reference": {"type": "constant", "value": 40},
  "metrics": {"signal": "force", "reference": "ref"}})";
}

}  // namespace ortholab::testing
