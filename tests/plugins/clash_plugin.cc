// Registers a type the built-ins already have.
#include <ortholab/ortholab.h>

namespace {
struct NoConfig {
  template <class Archive>
  void Serialize(Archive*) {}
};
class Nothing : public ortholab::ConfiguredController<NoConfig> {
 public:
  using ConfiguredController::ConfiguredController;
  void Reset(const ortholab::Plant&) override {}
  void Compute(const ortholab::Observation&, const std::vector<double>&, double,
               double*) override {}
};
}  // namespace

ORTHOLAB_PLUGIN(registrar) {
  registrar.Add(ortholab::MakeControllerEntry<Nothing, NoConfig>(
      "clash_fresh_type", "would be fine alone", "",
      {{"type", "clash_fresh_type"}}));
  registrar.Add(ortholab::MakeControllerEntry<Nothing, NoConfig>(
      "impedance", "clashes with the built-in", "", {{"type", "impedance"}}));
}
