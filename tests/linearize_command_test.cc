// `ortholab linearize` end to end through the binary: the JSON it prints,
// where it captures the state, and its errors (exit codes, the option named).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "test_models.h"
#include "test_util.h"

namespace ortholab {
namespace {

using nlohmann::json;
using testing::ReadAll;
using testing::TempDir;

using testing::Cli;
using testing::RunCli;

// Two motored hinges and a slide on a position servo (not a motor, so not
// linearised by default), with the end-effector site `ee`. The slide is
// normal to the arm's plane: nothing pushes it, it stays at 0.
std::string LinearizeArm() {
  return testing::ArmMjcf(
      R"(<option timestep="0.001" gravity="0 0 -9.81">)"
      R"(<flag contact="disable"/></option>)",
      {{R"(name="j1" type="hinge" axis="0 1 0" damping="2")", 0.3, 1},
       {R"(name="j2" type="hinge" axis="0 1 0" damping="1")", 0.2, 0.5, 0.02,
        R"(<body name="tool" pos="0.2 0 0">
             <joint name="j3" type="slide" axis="0 1 0" damping="5"/>
             <geom type="sphere" size="0.02" mass="0.1"/>
             <site name="ee"/>
           </body>)"}},
      testing::Section(
          "actuator",
          testing::JointElements("motor",
                                 {{"motor1", "j1"}, {"motor2", "j2"}}) +
              testing::JointElements("position",
                                     {{"slide_servo", "j3", R"(kp="100")"}})) +
          R"(<sensor>
               <actuatorfrc name="force" actuator="motor1"/>
               <jointpos name="position" joint="j1"/>
             </sensor>)");
}

// An experiment whose controller drives motor1 with a nonzero, varying
// torque (the impedance output), so tau at the capture step is informative.
std::string WriteExperiment(const TempDir& dir) {
  const std::string model = dir.Write("arm.xml", LinearizeArm());
  json spec = {
      {"name", "arm_lin"},
      {"model", model},
      {"duration", 1.0},
      {"controller",
       {{"type", "impedance"},
        {"md", 1.0},
        {"bd", 10.0},
        {"kd", 10.0},
        {"force_signal", "force"},
        {"position_signal", "position"},
        {"actuators", {"motor1"}}}},
      {"reference",
       {{"type", "step"}, {"initial", 0.0}, {"final", 0.5}, {"start_s", 0.0}}},
      {"metrics", {{"signal", "force"}, {"reference", "ref"}}},
      {"safety", {{"limits", {{{"signal", "force"}, {"max_abs", 100.0}}}}}}};
  return dir.Write("arm_lin.json", spec.dump(2));
}

Eigen::MatrixXd Matrix(const json& rows, int n_rows, int n_cols) {
  EXPECT_EQ(static_cast<int>(rows.size()), n_rows);
  Eigen::MatrixXd a(n_rows, n_cols);
  for (int r = 0; r < n_rows; ++r) {
    EXPECT_EQ(static_cast<int>(rows[r].size()), n_cols);
    for (int c = 0; c < n_cols; ++c) a(r, c) = rows[r][c].get<double>();
  }
  return a;
}

Eigen::VectorXd Vector(const json& v, int n) {
  EXPECT_EQ(static_cast<int>(v.size()), n);
  Eigen::VectorXd x(n);
  for (int i = 0; i < n; ++i) x(i) = v[i].get<double>();
  return x;
}

// Column `name` of a trace CSV at the row whose t is closest to t_s.
double TraceValue(const std::string& csv, const std::string& name, double t_s) {
  std::istringstream in(csv);
  std::string line, cell;
  std::getline(in, line);
  std::vector<std::string> header;
  for (std::istringstream h(line); std::getline(h, cell, ',');)
    header.push_back(cell);
  size_t col = 0;
  while (col < header.size() && header[col] != name) ++col;
  EXPECT_LT(col, header.size()) << name;
  double best_dt = 1e300, value = NAN;
  while (std::getline(in, line)) {
    std::vector<double> row;
    for (std::istringstream r(line); std::getline(r, cell, ',');)
      row.push_back(std::stod(cell));
    if (std::fabs(row[0] - t_s) < best_dt) {
      best_dt = std::fabs(row[0] - t_s);
      value = row[col];
    }
  }
  EXPECT_LT(best_dt, 1e-9) << "no row at t = " << t_s;
  return value;
}

TEST(LinearizeCommandTest, DefaultsLinearizeEveryMotoredJointAtT) {
  TempDir dir;
  const std::string exp = WriteExperiment(dir);
  Cli r = RunCli(dir, "linearize " + exp + " --t 0.25");
  ASSERT_EQ(r.code, 0) << r.err;
  json j = json::parse(r.out);
  EXPECT_EQ(j["experiment"], "arm_lin");
  EXPECT_EQ(j["joints"], json({"j1", "j2"}));
  EXPECT_EQ(j["actuators"], json({"motor1", "motor2"}));
  EXPECT_EQ(j["site"], "ee");
  EXPECT_EQ(j["axes"], json({"x", "y"}));
  EXPECT_EQ(j["k_s"].get<double>(), 1e-4);
  const double dt = j["dt_s"].get<double>(), t = j["t_s"].get<double>();
  EXPECT_EQ(dt, 0.001);
  // The first step whose state is at or after 0.25 s.
  EXPECT_NEAR(t, 0.25, 1e-9);
  Eigen::MatrixXd A = Matrix(j["A"], 4, 4), B = Matrix(j["B"], 4, 2),
                  C = Matrix(j["C"], 2, 4);
  Eigen::VectorXd w = Vector(j["w"], 4), w_o = Vector(j["w_o"], 2),
                  tau = Vector(j["tau"], 2), xi = Vector(j["xi"], 4),
                  next = Vector(j["xi_next"], 4), P = Vector(j["P"], 2);
  // Semi-implicit Euler: q+ = q + dt qd+, so dq+/dqd ~ dt (damping and
  // inertia coupling change it by O(dt^2 / M) ~ 1e-3 relative).
  EXPECT_NEAR(A(0, 2), dt, 0.05 * dt);
  EXPECT_NEAR(A(0, 0), 1.0, 1e-3);
  // The printed doubles round-trip, so the affine terms are exact at xi.
  EXPECT_LT((A * xi + B * tau + w - next).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((C * xi + w_o - P).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(C(0, 2), 0.0);

  // Against the run itself: the state captured at time t is the one the
  // trace row t was sensed from, and tau is the control applied in the step
  // that led there (row t - dt), here the impedance's nonzero output.
  Cli run =
      RunCli(dir, "run " + exp + " --trace --quiet --out " + dir.File("out"));
  ASSERT_EQ(run.code, 0) << run.err;
  const std::string csv = ReadAll(dir.File("out/arm_lin/trace.csv"));
  EXPECT_EQ(xi(0), TraceValue(csv, "position", t));
  EXPECT_EQ(tau(0), TraceValue(csv, "u.motor1", t - dt));
  EXPECT_NE(tau(0), 0.0);
  EXPECT_EQ(tau(1), 0.0);  // motor2 is not driven by this controller
}

TEST(LinearizeCommandTest, OptionsSelectJointsSiteAxesAndStep) {
  TempDir dir;
  const std::string exp = WriteExperiment(dir);
  Cli r = RunCli(dir, "linearize " + exp +
                          " --t 0.1 --joints j2 --site ee --axes z,x "
                          "--k-s 1e-5 --set controller.kd=20");
  ASSERT_EQ(r.code, 0) << r.err;
  json j = json::parse(r.out);
  EXPECT_EQ(j["joints"], json({"j2"}));
  EXPECT_EQ(j["actuators"], json({"motor2"}));
  EXPECT_EQ(j["axes"], json({"z", "x"}));
  EXPECT_EQ(j["k_s"].get<double>(), 1e-5);
  Matrix(j["A"], 2, 2);
  Matrix(j["B"], 2, 1);
  Eigen::MatrixXd C = Matrix(j["C"], 2, 2);
  EXPECT_EQ(C(0, 1), 0.0);
  EXPECT_EQ(C(1, 1), 0.0);
  // dP/dq2 of a 0.2 m link to the site: |(dz, dx)| = 0.2 m, up to the
  // central difference's k_s^2 / 6 * 0.2 m ~ 3e-12 and roundoff 1e-16 / k_s.
  EXPECT_NEAR(C.col(0).norm(), 0.2, 1e-9);
}

// --scheme forward: the MPC's one-sided scheme, which agrees with the
// central one to the differences' error (k_s = 1e-4 on the arm's smooth
// step: ~1e-6 relative in A; B is the same derivative, exact in forward),
// and keeps the affine terms exact at xi.
TEST(LinearizeCommandTest, ForwardSchemeAgreesWithTheCentralOne) {
  TempDir dir;
  const std::string exp = WriteExperiment(dir);
  Cli c = RunCli(dir, "linearize " + exp + " --t 0.25");
  Cli f = RunCli(dir, "linearize " + exp + " --t 0.25 --scheme forward");
  ASSERT_EQ(c.code, 0) << c.err;
  ASSERT_EQ(f.code, 0) << f.err;
  json jc = json::parse(c.out), jf = json::parse(f.out);
  EXPECT_EQ(jc["scheme"], "central");
  EXPECT_EQ(jf["scheme"], "forward");
  Eigen::MatrixXd Ac = Matrix(jc["A"], 4, 4), Af = Matrix(jf["A"], 4, 4);
  Eigen::MatrixXd Bc = Matrix(jc["B"], 4, 2), Bf = Matrix(jf["B"], 4, 2);
  EXPECT_NE(Ac, Af);  // another scheme, not the same numbers
  EXPECT_LT((Ac - Af).cwiseAbs().maxCoeff(), 1e-4 * Ac.cwiseAbs().maxCoeff());
  EXPECT_LT((Bc - Bf).cwiseAbs().maxCoeff(), 1e-4 * Bc.cwiseAbs().maxCoeff());
  Eigen::VectorXd w = Vector(jf["w"], 4), tau = Vector(jf["tau"], 2),
                  xi = Vector(jf["xi"], 4), next = Vector(jf["xi_next"], 4);
  EXPECT_LT((Af * xi + Bf * tau + w - next).cwiseAbs().maxCoeff(), 1e-12);
}

// Paper B's specs name their joints in the controller: they are the default.
TEST(LinearizeCommandTest, JointsDefaultToTheControllersOwn) {
  const std::string exp = "experiments/paper_b/tracking_pid.json";
  std::ifstream in(exp);
  if (!in) GTEST_SKIP() << exp << " is not there";
  const json spec = json::parse(in);
  ASSERT_TRUE(spec["controller"].contains("joints"));
  TempDir dir;
  Cli r = RunCli(dir, "linearize " + exp + " --t 0.5");
  ASSERT_EQ(r.code, 0) << r.err;
  json j = json::parse(r.out);
  EXPECT_EQ(j["joints"], spec["controller"]["joints"]);
  if (spec["controller"].contains("actuators"))
    EXPECT_EQ(j["actuators"], spec["controller"]["actuators"]);
  const int k = static_cast<int>(j["joints"].size());
  Matrix(j["A"], 2 * k, 2 * k);
  Matrix(j["B"], 2 * k, k);
}

struct BadCase {
  const char* label;
  std::string args;
  int code;
  std::string option;  // the message must name it
  std::string text;
};

class LinearizeCommandBadInput : public ::testing::TestWithParam<BadCase> {};

TEST_P(LinearizeCommandBadInput, ExitsWithAMessageNamingTheOption) {
  const BadCase& c = GetParam();
  TempDir dir;
  const std::string exp = WriteExperiment(dir);
  Cli r = RunCli(dir, "linearize " + exp + " " + c.args);
  EXPECT_EQ(r.code, c.code) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
  EXPECT_NE(r.err.find(c.option), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(c.text), std::string::npos) << r.err;
}

INSTANTIATE_TEST_SUITE_P(
    Linearize, LinearizeCommandBadInput,
    ::testing::Values(
        BadCase{"beyond_duration", "--t 1.5", 2, "--t",
                "expected a time in [0, 1] s"},
        BadCase{"negative_t", "--t -1", 2, "--t", "got -1"},
        BadCase{"set_shortens_run", "--t 0.8 --set duration=0.5", 2, "--t",
                "expected a time in [0, 0.5] s"},
        BadCase{"unknown_joint", "--t 0.1 --joints j1,nope", 2, "--joints",
                "no joint 'nope' in the model (joints: j1, j2, j3)"},
        BadCase{"joint_without_motor", "--t 0.1 --joints j3", 2, "--joints",
                "joint 'j3' has no motor"},
        BadCase{"repeated_joint", "--t 0.1 --joints j1,j1", 2, "--joints",
                "distinct"},
        BadCase{"unknown_site", "--t 0.1 --site tip", 2, "--site",
                "no site 'tip' in the model (sites: ee)"},
        BadCase{"unknown_axis", "--t 0.1 --axes x,w", 2, "--axes",
                "expected x, y or z, got 'w'"},
        BadCase{"repeated_axis", "--t 0.1 --axes x,x", 2, "--axes", "distinct"},
        BadCase{"bad_step", "--t 0.1 --k-s 2", 2, "--k-s",
                "expected a number in (0, 1), got 2"},
        BadCase{"bad_scheme", "--t 0.1 --scheme backward", 2, "--scheme",
                "expected central or forward, got 'backward'"},
        BadCase{"missing_t", "", 2, "--t", "required"},
        // The run stops at its first step (safety limit) before t: exit 3.
        BadCase{"run_fails_first",
                "--t 0.5 --set safety.limits.0.max_abs=1e-12", 3, "--t 0.5",
                "safety_limit"}),
    [](const auto& info) { return std::string(info.param.label); });

}  // namespace
}  // namespace ortholab
