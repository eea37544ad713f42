// A controller without fields that does nothing: the failing test plugins
// register it under their types.
#pragma once

#include <ortholab/ortholab.h>

namespace ortholab_test {

struct NoConfig {
  template <class Archive>
  void Serialize(Archive*) {}
};

class Nothing : public ortholab::ConfiguredController<NoConfig> {
 public:
  using ConfiguredController::ConfiguredController;
  void Reset(const ortholab::PlantView&) override {}
  void Compute(const ortholab::Observation&, const std::vector<double>&, double,
               double*) override {}
};

inline ortholab::ControllerEntry NothingEntry(const std::string& type) {
  return ortholab::MakeControllerEntry<Nothing, NoConfig>(
      type, "does nothing (test plugin)", "", {{"type", type}});
}

}  // namespace ortholab_test
