// A run's identity: the files an MJCF reads found as MuJoCo finds them, the
// CSV and controller files of a spec, names that survive a moved folder,
// and the reasons a stored identity is not the current one.
#include "report/identity.h"

#include <gtest/gtest.h>
#include <ortholab/plant.h>

#include <cstdint>
#include <cstring>
#include <filesystem>

#include "controllers/impedance.h"
#include "controllers/registry.h"
#include "core/error.h"
#include "qp/kernel_isa.h"
#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// A binary STL tetrahedron.
std::string Tetrahedron() {
  std::string stl(80, '\0');
  const uint32_t n = 4;
  stl.append(reinterpret_cast<const char*>(&n), 4);
  const float v[4][3] = {{0, 0, 0}, {.1f, 0, 0}, {0, .1f, 0}, {0, 0, .1f}};
  const int faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  for (const auto& f : faces) {
    const float normal[3] = {0, 0, 0};
    stl.append(reinterpret_cast<const char*>(normal), 12);
    for (int k : f) stl.append(reinterpret_cast<const char*>(v[k]), 12);
    stl.append(2, '\0');
  }
  return stl;
}

// A 2 x 2 height field in MuJoCo's custom binary format.
std::string HeightField() {
  const int32_t rows = 2, cols = 2;
  const float data[4] = {0, .5f, .5f, 1};
  std::string s(reinterpret_cast<const char*>(&rows), 4);
  s.append(reinterpret_cast<const char*>(&cols), 4);
  s.append(reinterpret_cast<const char*>(data), sizeof(data));
  return s;
}

// The spring model split over an include (in a subfolder, itself including
// another file: paths relative to the main model's folder, as in MuJoCo
// 2.2.2) with a mesh and a height field, both under meshdir.
void WriteModel(const TempDir& d, const std::string& at,
                const std::string& stiffness = "800") {
  d.Write(at + "/probe.xml", R"(<mujoco>
  <compiler meshdir="meshes"/>
  <include file="parts/assets.xml"/>
  <option timestep="0.001" gravity="0 0 0"/>
  <worldbody>
    <geom type="hfield" hfield="floor" pos="0 0 -1"/>
    <include file="parts/carriage.xml"/>
  </worldbody>
  <actuator><position name="drive" joint="x" kp="40000"/></actuator>
  <sensor><actuatorfrc name="force" actuator="drive"/>
          <jointpos name="position" joint="x"/></sensor>
</mujoco>)");
  d.Write(at + "/parts/assets.xml", R"(<mujoco><asset>
  <mesh name="tip" file="tip.stl"/>
  <hfield name="floor" file="floor.bin" size="1 1 .1 .1"/>
</asset></mujoco>)");
  d.Write(at + "/parts/carriage.xml", R"(<mujoco>
  <body><joint name="x" type="slide" stiffness=")" +
                                          stiffness + R"("/>
    <geom type="mesh" mesh="tip" mass="1"/></body>
  <include file="parts/empty_site.xml"/>
</mujoco>)");
  d.Write(at + "/parts/empty_site.xml",
          "<mujoco><site name=\"s\" pos=\"0 0 1\"/></mujoco>");
  d.Write(at + "/meshes/tip.stl", Tetrahedron());
  d.Write(at + "/meshes/floor.bin", HeightField());
}

std::vector<std::string> Names(const std::vector<ModelFile>& files) {
  std::vector<std::string> out;
  for (const auto& f : files) out.push_back(f.name);
  return out;
}

TEST(IdentityTest, ListsIncludesMeshesAndHeightFieldsAsMujocoFindsThem) {
  TempDir d;
  WriteModel(d, "m");
  const std::vector<ModelFile> files = ListModelFiles(d.File("m/probe.xml"));
  EXPECT_EQ(Names(files),
            (std::vector<std::string>{
                "probe.xml", "parts/assets.xml", "parts/carriage.xml",
                "parts/empty_site.xml", "meshes/tip.stl", "meshes/floor.bin"}));
  for (const auto& f : files)
    EXPECT_TRUE(fs::is_regular_file(f.path)) << f.name << " at " << f.path;
  // MuJoCo loads the same model from the same files.
  EXPECT_NO_THROW(LoadModel(d.File("m/probe.xml")));
}

TEST(IdentityTest, AnUnreadableIncludeIsAnInputErrorNamingIt) {
  TempDir d;
  WriteModel(d, "m");
  fs::remove(d.File("m/parts/carriage.xml"));
  const InputError e =
      testing::ErrorOf([&] { ListModelFiles(d.File("m/probe.xml")); });
  EXPECT_NE(e.file().find("parts/carriage.xml"), std::string::npos) << e.what();
  d.Write("m/parts/carriage.xml", "<mujoco><body>");
  EXPECT_NE(testing::ErrorOf([&] { ListModelFiles(d.File("m/probe.xml")); })
                .file()
                .find("parts/carriage.xml"),
            std::string::npos);
}

TEST(IdentityTest, TextureDirAbsolutePathsAndStrippathFollowMujoco) {
  TempDir d;
  d.Write("t/model.xml", R"(<mujoco>
  <compiler texturedir="tex/" meshdir="/abs/meshes"/>
  <asset>
    <texture name="sky" type="skybox" fileright="r.png" fileup="u.png"/>
    <texture name="wood" type="2d" file="wood.png"/>
    <mesh name="a" file="a.stl"/>
    <skin name="k" file="/elsewhere/k.skn"/>
  </asset>
  <compiler strippath="false"/>
</mujoco>)");
  EXPECT_EQ(Names(ListModelFiles(d.File("t/model.xml"))),
            (std::vector<std::string>{"model.xml", "tex/r.png", "tex/u.png",
                                      "tex/wood.png", "/abs/meshes/a.stl",
                                      "/elsewhere/k.skn"}));
  d.Write("t/model.xml", R"(<mujoco>
  <compiler strippath="true" meshdir="m"/>
  <asset><mesh name="a" file="deep/folder/a.stl"/></asset>
</mujoco>)");
  EXPECT_EQ(Names(ListModelFiles(d.File("t/model.xml"))),
            (std::vector<std::string>{"model.xml", "m/a.stl"}));
}

class IdentitySpecTest : public ::testing::Test {
 protected:
  ExperimentSpec Spec(const std::string& at) {
    Json doc = testing::SpringSpec();
    doc["model"] = "model/probe.xml";
    doc["reference"] = {{"type", "csv"}, {"file", "ref.csv"}, {"column", "f"}};
    return ParseExperiment(doc, dir_.File(at + "/exp.json"));
  }
  void Write(const std::string& at) {
    WriteModel(dir_, at + "/model");
    dir_.Write(at + "/ref.csv", "t,f\n0,0\n0.5,40\n");
  }
  TempDir dir_;
};

TEST_F(IdentitySpecTest, CoversEveryFileNamedAsTheSpecWroteIt) {
  Write("a");
  const Json id = RunIdentity(Spec("a"));
  std::vector<std::string> names;
  for (auto it = id["files"].begin(); it != id["files"].end(); ++it)
    names.push_back(it.key());
  EXPECT_EQ(names,
            (std::vector<std::string>{
                "model/meshes/floor.bin", "model/meshes/tip.stl",
                "model/parts/assets.xml", "model/parts/carriage.xml",
                "model/parts/empty_site.xml", "model/probe.xml", "ref.csv"}));
  EXPECT_EQ(id["mujoco"], mj_versionString());
  for (const char* key :
       {"version", "git_commit", "compiler", "build_type", "isa"})
    EXPECT_TRUE(id["ortholab"].contains(key)) << key;
  EXPECT_EQ(id["plugins"], Json::object());
  EXPECT_EQ(BuildIdentity()["ortholab"], id["ortholab"]);
  // The QP kernels' path this process takes comes first (qp/kernel_isa.h).
  const std::string isa = id["ortholab"]["isa"];
  EXPECT_EQ(isa.rfind(std::string(KernelIsaName(ActiveKernelIsa())) + " ", 0),
            0u)
      << isa;
}

TEST_F(IdentitySpecTest, CoversTheCsvFilesOfJointReferences) {
  Write("a");
  dir_.Write("a/qd.csv", "t,v\n0,0\n0.5,0\n");
  dir_.Write("a/q.csv", "t,p\n0,0.01\n0.5,0.01\n");
  Json doc = testing::SpringSpec();
  doc["model"] = "model/probe.xml";
  doc.erase("reference");
  const Json csv = {{"type", "csv"}, {"file", "q.csv"}, {"column", "p"}};
  doc["joint_reference"] = {
      {"joints",
       {{{"joint", "x"},
         {"q", csv},
         {"qd", {{"type", "csv"}, {"file", "qd.csv"}, {"column", "v"}}}}}}};
  doc["metrics"] = {{"signal", "force"}, {"reference", 40.0}};
  const Json id = RunIdentity(ParseExperiment(doc, dir_.File("a/exp.json")));
  EXPECT_TRUE(id["files"].contains("q.csv")) << id.dump();
  EXPECT_TRUE(id["files"].contains("qd.csv")) << id.dump();
}

TEST_F(IdentitySpecTest, TwoCopiesInOtherFoldersHaveOneIdentity) {
  Write("a");
  Write("elsewhere/b");
  EXPECT_EQ(RunIdentity(Spec("a")), RunIdentity(Spec("elsewhere/b")));
}

TEST_F(IdentitySpecTest, AnEditedIncludeMeshOrCsvChangesItsEntryOnly) {
  Write("a");
  const Json before = RunIdentity(Spec("a"));
  WriteModel(dir_, "a/model", "3000");
  Json after = RunIdentity(Spec("a"));
  EXPECT_EQ(IdentityDifferences(before, after),
            std::vector<std::string>{"model/parts/carriage.xml changed"});
  dir_.Write("a/model/meshes/tip.stl", Tetrahedron() + "x");
  dir_.Write("a/ref.csv", "t,f\n0,0\n0.5,41\n");
  EXPECT_EQ(IdentityDifferences(before, RunIdentity(Spec("a"))),
            (std::vector<std::string>{"model/meshes/tip.stl changed",
                                      "model/parts/carriage.xml changed",
                                      "ref.csv changed"}));
  // The cache hashes each path once: what one command sees stays fixed.
  IdentityCache cache;
  const Json first = RunIdentity(Spec("a"), &cache);
  dir_.Write("a/ref.csv", "t,f\n0,0\n0.5,42\n");
  EXPECT_EQ(RunIdentity(Spec("a"), &cache), first);
  EXPECT_NE(RunIdentity(Spec("a")), first);
}

TEST_F(IdentitySpecTest, ADeclaredControllerFileIsCoveredWithItsIncludes) {
  // pid3's `model` is a FieldMeta::file field.
  const ControllerEntry* pid3 = FindController("pid3");
  ASSERT_NE(pid3, nullptr);
  bool declared = false;
  for (const auto& f : pid3->fields) declared |= f.name == "model" && f.file;
  EXPECT_TRUE(declared);
  dir_.Write("p/arm.xml", pid3->example_mjcf);
  dir_.Write("p/ctrl/arm_model.xml",
             "<mujoco><include file=\"body.xml\"/></mujoco>");
  // The include holds the whole model: the root's children.
  std::string body = pid3->example_mjcf;
  body = body.substr(body.find('>', body.find("<mujoco")) + 1);
  body = "<mujoco>" + body;
  dir_.Write("p/ctrl/body.xml", body);
  Json doc = {{"name", "arm"},
              {"model", "arm.xml"},
              {"duration", 0.01},
              {"controller", pid3->example_config},
              {"reference", {{"type", "constant"}, {"value", 0.1}}},
              {"metrics", {{"signal", "q1"}, {"reference", "ref"}}}};
  doc["controller"]["type"] = "pid3";
  doc["controller"]["model"] = "ctrl/arm_model.xml";
  const ExperimentSpec spec = ParseExperiment(doc, dir_.File("p/exp.json"));
  const Json files = RunIdentity(spec)["files"];
  EXPECT_TRUE(files.contains("arm.xml")) << files.dump();
  EXPECT_TRUE(files.contains("ctrl/arm_model.xml")) << files.dump();
  EXPECT_TRUE(files.contains("ctrl/body.xml")) << files.dump();
  EXPECT_EQ(files.size(), 3u) << files.dump();
}

// An admittance's inner controller is a controller spec of its own: its
// declared `model` is covered too.
TEST_F(IdentitySpecTest, AnInnerControllersFileIsCovered) {
  const ControllerEntry* adm = FindController("admittance");
  ASSERT_NE(adm, nullptr);
  ASSERT_TRUE(adm->example_config.contains("inner"));
  dir_.Write("q/robot.xml", adm->example_mjcf);
  dir_.Write("q/inner/robot.xml", adm->example_mjcf);
  Json doc = {{"name", "adm"},
              {"model", "robot.xml"},
              {"duration", 0.01},
              {"controller", adm->example_config},
              {"metrics", {{"signal", "t"}}}};
  doc["controller"]["type"] = "admittance";
  doc["controller"]["inner"]["model"] = "inner/robot.xml";
  const ExperimentSpec spec = ParseExperiment(doc, dir_.File("q/exp.json"));
  const Json files = RunIdentity(spec)["files"];
  EXPECT_EQ(files.size(), 2u) << files.dump();
  EXPECT_TRUE(files.contains("inner/robot.xml")) << files.dump();
}

TEST(IdentityTest, DifferencesNameWhatChanged) {
  const Json a = {{"files", {{"probe.xml", "1"}, {"ref.csv", "2"}}},
                  {"plugins", {{"libp.so", {{"fnv1a64", "3"}}}}},
                  {"ortholab", {{"git_commit", "abc"}}},
                  {"mujoco", "2.2.2"}};
  EXPECT_TRUE(IdentityDifferences(a, a).empty());
  Json b = a;
  b["files"]["probe.xml"] = "9";
  b["files"].erase("ref.csv");
  b["files"]["new.csv"] = "4";
  b["plugins"]["libp.so"]["fnv1a64"] = "5";
  b["ortholab"]["git_commit"] = "def";
  b["mujoco"] = "2.3.0";
  EXPECT_EQ(IdentityDifferences(a, b),
            (std::vector<std::string>{
                "new.csv added", "probe.xml changed", "ref.csv removed",
                "plugin libp.so changed", "ortholab build changed",
                "MuJoCo version changed"}));
  EXPECT_EQ(IdentityDifferences(nullptr, a),
            std::vector<std::string>{"no identity (an older result)"});
}

TEST(IdentityTest, RerunReasonsCountVariantsAndNameAFewReasons) {
  RerunReasons r;
  EXPECT_EQ(r.Message(), "");
  r.Add({"probe.xml changed"});
  EXPECT_EQ(r.Message(), "1 variant rerun: probe.xml changed");
  r.Add({"probe.xml changed", "ref.csv changed"});
  r.Add({"a.csv changed", "b.csv changed"});
  EXPECT_EQ(r.count(), 3);
  EXPECT_EQ(r.Message(),
            "3 variants rerun: probe.xml changed, a.csv changed, b.csv "
            "changed, ...");
}

// The spec files "extends" merged in are part of the identity, named from
// the spec's folder: editing one reruns the run even when the resolved spec
// stays as it was.
TEST(IdentityTest, NamesTheSpecFilesExtendsMergedIn) {
  TempDir dir;
  dir.Write("robots/spring.xml", kSpringExampleMjcf);
  const std::string base_text = R"({
      "model": "spring.xml", "duration": 2.0,
      "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800},
      "metrics": {"signal": "force", "reference": "ref"}})";
  dir.Write("robots/spring.json", base_text);
  dir.Write("robots/stiff.json",
            R"({"extends": "spring.json", "controller": {"kd": 1600}})");
  const std::string run = dir.Write("runs/run.json", R"({
    "extends": ["../robots/stiff.json"], "name": "run",
    "reference": {"type": "step", "final": 40}})");
  const Json before = RunIdentity(LoadExperiment(run));
  EXPECT_TRUE(before["files"].contains("../robots/stiff.json"))
      << before["files"].dump();
  EXPECT_TRUE(before["files"].contains("../robots/spring.json"));
  // Spaces only: the same resolved spec, another file.
  dir.Write("robots/spring.json", base_text + "  ");
  const Json after = RunIdentity(LoadExperiment(run));
  EXPECT_EQ(IdentityDifferences(before, after),
            std::vector<std::string>({"../robots/spring.json changed"}));
}

}  // namespace
}  // namespace ortholab
