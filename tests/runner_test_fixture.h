// The runner fixture shared by runner_test.cc and runner_integrator_test.cc.
#pragma once

#include <gtest/gtest.h>

#include "controllers/impedance.h"
#include "experiment/runner.h"
#include "test_util.h"

namespace ortholab::testing {

// spring_1dof in miniature: the registry's example plant.
inline const char* const kSpringXml = kSpringExampleMjcf;

class RunnerTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_.Write("spring.xml", kSpringXml); }
  ExperimentSpec Spec(const Json& doc) {
    return ParseExperiment(doc, dir_.File("spec.json"));
  }
  RunOutput Run(const Json& doc) {
    ExperimentSpec spec = Spec(doc);
    ModelPtr model = LoadExperimentModel(spec);
    return RunExperiment(spec, model.get());
  }
  TempDir dir_;
};

}  // namespace ortholab::testing
