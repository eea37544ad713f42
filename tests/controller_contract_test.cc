// One contract, every registered controller (Crocoddyl-style): each runs on
// the example model its registry entry ships, through the same
// RunControllerContract that `ortholab controllers TYPE --check` runs. Then
// the contract itself, on controllers that break it on purpose.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>

#include "controllers/impedance.h"
#include "controllers/registry.h"
#include "core/error.h"
#include "experiment/contract.h"
#include "model/binding.h"
#include "plant/plant.h"

namespace ortholab {
namespace {

class ControllerContract : public ::testing::TestWithParam<ControllerEntry> {};

TEST_P(ControllerContract, PassesEveryCheck) {
  const ControllerEntry& e = GetParam();
  std::vector<ContractResult> results = RunControllerContract(e);
  ASSERT_EQ(results.size(), 10u);
  for (const auto& r : results) {
    EXPECT_TRUE(r.ok) << r.check << ": " << r.detail;
  }
  // Built-in controllers all bind names, so a model without them must be
  // an InputError rather than a Reset that quietly succeeds.
  if (e.source == "built-in") {
    EXPECT_EQ(results.back().check, "missing names are InputErrors");
    EXPECT_EQ(results.back().detail, "");
  }
}

TEST_P(ControllerContract, ParsesThroughTheRegistryLikeTheContract) {
  // The registry's own path (what a spec uses) agrees with the entry's.
  const ControllerEntry& e = GetParam();
  ControllerSpec spec =
      ParseControllerSpec(e.example_config, "example", "controller");
  EXPECT_EQ(spec.type, e.type);
  ControllerSpec again =
      ParseControllerSpec(ControllerSpecToJson(spec), "example", "controller");
  EXPECT_EQ(again.ConfigJson(), spec.ConfigJson());
}

INSTANTIATE_TEST_SUITE_P(
    AllRegistered, ControllerContract,
    ::testing::ValuesIn(ControllerRegistry()),
    [](const ::testing::TestParamInfo<ControllerEntry>& info) {
      return info.param.type;
    });

TEST(ControllerRegistryTest, TypesAreUniqueAndNamed) {
  std::set<std::string> seen;
  for (const auto& e : ControllerRegistry()) {
    EXPECT_FALSE(e.type.empty());
    EXPECT_FALSE(e.summary.empty());
    EXPECT_TRUE(seen.insert(e.type).second) << "duplicate type " << e.type;
  }
  EXPECT_GE(seen.size(), 1u);
}

TEST(ControllerRegistryTest, UnknownTypeNamesThePathAndTheChoices) {
  try {
    ParseControllerSpec(Json{{"type", "pidd"}}, "exp.json", "controller");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "controller.type");
    EXPECT_NE(std::string(e.what()).find("impedance"), std::string::npos)
        << e.what();
  }
}

// A controller that breaks one rule of the contract, chosen by `mode`.
struct BrokenConfig {
  std::string mode = "none";
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(mode), {"", "which rule to break"});
  }
};

class Broken : public ConfiguredController<BrokenConfig> {
 public:
  using ConfiguredController::ConfiguredController;
  void Reset(const PlantView& plant) override {
    if (config_.mode == "bad_reset") throw std::runtime_error("boom");
    actuator_ = BindActuators(plant, {"drive"}, "actuator")[0];
    nu_ = plant.model()->nu;
    if (config_.mode != "stateful") calls_ = 0;  // stateful: forgets to
  }
  void Compute(const Observation&, const std::vector<double>&, double,
               double* ctrl) override {
    ++calls_;
    const std::string& m = config_.mode;
    if (m == "nan" && calls_ == 3)
      ctrl[actuator_] = std::nan("");
    else if (m == "past_nu")
      ctrl[nu_] = 1.0;
    else if (m == "throws" && calls_ == 2)
      throw std::runtime_error("solver");
    else
      ctrl[actuator_] = 0.01 * calls_;
  }
  std::vector<std::string> signal_names() const override { return {"calls"}; }
  void Signals(double* out) const override {
    out[0] = calls_;
    if (config_.mode == "past_signals") out[1] = 0.0;
  }

 private:
  int actuator_ = -1, nu_ = 0, calls_ = 0;
};

ControllerEntry BrokenEntry(const std::string& mode) {
  return MakeControllerEntry<Broken, BrokenConfig>(
      "broken", "breaks the contract", kSpringExampleMjcf,
      {{"type", "broken"}, {"mode", mode}});
}

// The checks of `mode` that fail, by name.
std::set<std::string> Failing(const std::string& mode) {
  std::set<std::string> out;
  for (const auto& r : RunControllerContract(BrokenEntry(mode))) {
    if (!r.ok) out.insert(r.check);
  }
  return out;
}

TEST(RunControllerContractTest, AWellBehavedControllerPasses) {
  EXPECT_EQ(Failing("none"), std::set<std::string>());
}

TEST(RunControllerContractTest, EachBrokenRuleIsNamed) {
  EXPECT_EQ(Failing("nan"), std::set<std::string>{"finite output"});
  EXPECT_EQ(Failing("past_nu"),
            std::set<std::string>{"no writes past the actuator count"});
  EXPECT_EQ(Failing("past_signals"),
            std::set<std::string>{
                "output size (Signals writes signal_names().size() values)"});
  // Calls are counted across Reset; a fresh one starts again.
  EXPECT_EQ(Failing("stateful"),
            (std::set<std::string>{"Reset gives the same output again"}));
}

TEST(RunControllerContractTest, FailuresStopDependentChecksWithAReason) {
  std::vector<ContractResult> r =
      RunControllerContract(BrokenEntry("bad_reset"));
  ASSERT_EQ(r.size(), 10u);
  EXPECT_TRUE(r[0].ok);  // builds
  EXPECT_FALSE(r[3].ok);
  EXPECT_EQ(r[3].detail, "boom");
  for (size_t i = 4; i < r.size(); ++i) {
    EXPECT_FALSE(r[i].ok);
    EXPECT_EQ(r[i].detail.rfind("not run: Reset failed", 0), 0u) << r[i].check;
  }
  r = RunControllerContract(BrokenEntry("throws"));
  EXPECT_FALSE(r[5].ok);
  EXPECT_NE(r[5].detail.find("Compute threw at step 1: solver"),
            std::string::npos)
      << r[5].detail;

  // An unknown key and a config the factory rejects.
  ControllerEntry e = BrokenEntry("none");
  e.example_config["mode"] = 3;
  r = RunControllerContract(e);
  EXPECT_FALSE(r[0].ok);
  EXPECT_NE(r[0].detail.find("controller.mode"), std::string::npos)
      << r[0].detail;
  // The example model must load.
  e = BrokenEntry("none");
  e.example_mjcf = "<mujoco><bad";
  r = RunControllerContract(e);
  EXPECT_FALSE(r[3].ok);
  EXPECT_NE(r[3].detail.find("does not load"), std::string::npos);
}

}  // namespace
}  // namespace ortholab
