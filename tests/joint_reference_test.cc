#include "experiment/joint_reference.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "controllers/impedance.h"
#include "core/error.h"
#include "core/input.h"
#include "experiment/runner.h"
#include "experiment/spec.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::ErrorOf;
using testing::SpringSpec;
using testing::TempDir;

const std::string kPaperB =
    std::string(ORTHOLAB_TEST_SOURCE_DIR) + "/experiments/paper_b/";

// Paper B's 7-joint MPC tracking spec written with positions only.
Json PositionOnlyDoc() {
  return ParseJsonText(
      ReadTextFile(kPaperB + "tracking_mpc_7dof_position_only.json",
                   kMaxJsonBytes),
      "tracking_mpc_7dof_position_only.json");
}

ExperimentSpec ParsePositionOnly(const Json& doc) {
  return ParseExperiment(doc, kPaperB + "tracking_mpc_7dof_position_only.json");
}

// The shipped explicit-velocity spec and its position-only version give the
// same controller input (each generated velocity is the function written
// by hand), so the same metrics, bit for bit.
TEST(JointReferenceTest, PositionOnlySevenJointMpcMatchesExplicitVelocities) {
  const ExperimentSpec explicit_spec =
      LoadExperiment(kPaperB + "tracking_mpc_7dof.json");
  const ExperimentSpec named =
      LoadExperiment(kPaperB + "tracking_mpc_7dof_position_only.json");
  ASSERT_TRUE(named.joint_reference.has_value());
  EXPECT_TRUE(named.reference.empty());
  for (const JointReference& j : named.joint_reference->joints) {
    EXPECT_FALSE(j.qd.has_value()) << j.joint;
  }
  ModelPtr model = LoadExperimentModel(explicit_spec);
  const RunOutput a = RunExperiment(explicit_spec, model.get());
  const RunOutput b = RunExperiment(named, model.get());
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.steps, b.steps);
  // Every number equal; only the echoed reference column names differ.
  EXPECT_EQ(b.metrics["reference"], "ref.q.j2");
  EXPECT_EQ(b.metrics["windows"]["joint5"]["reference"], "ref.q.j5");
  Json ma = a.metrics, mb = b.metrics;
  for (Json* m : {&ma, &mb}) {
    m->erase("reference");
    (*m)["windows"]["joint5"].erase("reference");
  }
  EXPECT_EQ(ma.dump(), mb.dump());
  // The references the controller saw: ref_i and ref.<kind>.<joint>.
  const std::vector<std::string> joints = {"j1", "j2", "j3", "j4",
                                           "j5", "j6", "j7"};
  for (size_t i = 0; i < 14; ++i) {
    const std::string column =
        std::string(i < 7 ? "ref.q." : "ref.qd.") + joints[i % 7];
    ASSERT_EQ(b.trace.columns[1 + i], column);
    EXPECT_EQ(a.trace.values[1 + i], b.trace.values[1 + i]) << column;
    for (double v : b.trace.values[1 + i]) {
      if (v == 0.0) ASSERT_FALSE(std::signbit(v)) << column;  // "-0" in csv
    }
  }
}

TEST(JointReferenceTest, AnInconsistentVelocityNamesBothReferences) {
  Json doc = PositionOnlyDoc();
  // Zero velocity for the moving joint j2 (joints.1).
  doc["joint_reference"]["joints"][1]["qd"] = {{"type", "constant"},
                                               {"value", 0.0}};
  const InputError e = ErrorOf([&] { ParsePositionOnly(doc); });
  EXPECT_EQ(e.path(), "joint_reference.joints.1.qd");
  for (const char* part :
       {"ref.qd.j2", "ref.q.j2", "joint_reference.joints.1.q",
        "joint_reference.qd_tolerance = 0.001"}) {
    EXPECT_NE(e.message().find(part), std::string::npos)
        << part << " in " << e.what();
  }
  // The velocity written by hand, to 5 digits: within the default
  // tolerance, outside a tighter one (a settable field).
  doc["joint_reference"]["joints"][1]["qd"] = {
      {"type", "sine"}, {"amplitude", 1.25664}, {"frequency_hz", 0.2}};
  EXPECT_NO_THROW(ParsePositionOnly(doc));
  doc["joint_reference"]["qd_tolerance"] = 1e-6;
  EXPECT_EQ(ErrorOf([&] { ParsePositionOnly(doc); }).path(),
            "joint_reference.joints.1.qd");
}

TEST(JointReferenceTest, AnInconsistentAccelerationIsCheckedToo) {
  Json doc = PositionOnlyDoc();
  doc["joint_reference"]["joints"][1]["qdd"] = {{"type", "constant"},
                                                {"value", 0.0}};
  const InputError e = ErrorOf([&] { ParsePositionOnly(doc); });
  EXPECT_EQ(e.path(), "joint_reference.joints.1.qdd");
  EXPECT_NE(e.message().find("second derivative of ref.q.j2"),
            std::string::npos)
      << e.what();
}

TEST(JointReferenceTest, SpecRejectsDuplicatesAndBothForms) {
  Json doc = PositionOnlyDoc();
  doc["joint_reference"]["joints"][2]["joint"] = "j2";
  EXPECT_EQ(ErrorOf([&] { ParsePositionOnly(doc); }).path(),
            "joint_reference.joints.2.joint");
  doc = PositionOnlyDoc();
  doc["reference"] = {{"type", "constant"}, {"value", 0.0}};
  EXPECT_EQ(ErrorOf([&] { ParsePositionOnly(doc); }).path(), "joint_reference");
}

TEST(JointReferenceTest, ChannelsPutTheControllersFirstThenLogTheRest) {
  const ExperimentSpec spec = ParsePositionOnly(PositionOnlyDoc());
  ModelPtr model = LoadExperimentModel(spec);
  JointReferenceSpec jr;
  jr.joints.resize(2);
  jr.joints[0].joint = "j2";
  jr.joints[1].joint = "j5";
  jr.joints[1].qd = SignalSpec();
  const std::vector<ReferenceChannel> c = JointReferenceChannels(
      jr, {"qd.j5", "qdd.j2", "q.j5"}, model.get(), "spec.json");
  std::vector<std::string> columns;
  for (const ReferenceChannel& r : c) columns.push_back(r.column);
  EXPECT_EQ(columns,
            (std::vector<std::string>{"ref.qd.j5", "ref.qdd.j2", "ref.q.j5",
                                      "ref.q.j2", "ref.qd.j2"}));
  // A given qd is used as it is; a derived one is the position's rate.
  EXPECT_EQ(c[0].signal, &*jr.joints[1].qd);
  EXPECT_EQ(c[0].order, 0);
  EXPECT_EQ(c[1].signal, &jr.joints[0].q);
  EXPECT_EQ(c[1].order, 2);
  EXPECT_EQ(c[4].order, 1);

  const InputError missing = ErrorOf(
      [&] { JointReferenceChannels(jr, {"q.j3"}, model.get(), "spec.json"); });
  EXPECT_EQ(missing.path(), "joint_reference.joints");
  EXPECT_NE(missing.message().find("joints given: j2, j5"), std::string::npos)
      << missing.what();
  jr.joints[0].joint = "nope";
  const InputError unknown = ErrorOf(
      [&] { JointReferenceChannels(jr, {}, model.get(), "spec.json"); });
  EXPECT_EQ(unknown.path(), "joint_reference.joints.0.joint");
  EXPECT_NE(unknown.message().find("j1, j2"), std::string::npos)
      << unknown.what();
}

TEST(JointReferenceTest, AControllerWithPositionalReferencesRefusesThem) {
  TempDir dir;
  dir.Write("spring.xml", kSpringExampleMjcf);
  Json doc = SpringSpec();
  doc.erase("reference");
  doc["joint_reference"] = {
      {"joints",
       {{{"joint", "x"}, {"q", {{"type", "constant"}, {"value", 1}}}}}}};
  doc["metrics"] = {{"signal", "force"}, {"reference", 40.0}};
  const ExperimentSpec spec = ParseExperiment(doc, dir.File("spec.json"));
  ModelPtr model = LoadExperimentModel(spec);
  const InputError e = ErrorOf([&] { RunExperiment(spec, model.get()); });
  EXPECT_EQ(e.path(), "joint_reference");
  EXPECT_NE(e.message().find("positional"), std::string::npos) << e.what();
}

}  // namespace
}  // namespace ortholab
