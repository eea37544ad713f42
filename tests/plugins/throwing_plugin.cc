// Fails while registering, after adding one type (which must not appear).
#include <ortholab/ortholab.h>

#include <stdexcept>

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
      "throwing_first", "added before the throw", "",
      {{"type", "throwing_first"}}));
  throw std::runtime_error("calibration table missing");
}
