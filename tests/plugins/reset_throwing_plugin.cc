// A controller that throws from Reset, when the run has started.
#include <stdexcept>

#include "nothing_controller.h"

namespace {

class ThrowsInReset : public ortholab_test::Nothing {
 public:
  using Nothing::Nothing;
  void Reset(const ortholab::PlantView&) override {
    throw std::runtime_error("calibration lost in Reset");
  }
};

}  // namespace

ORTHOLAB_PLUGIN(registrar) {
  registrar.Add(
      ortholab::MakeControllerEntry<ThrowsInReset, ortholab_test::NoConfig>(
          "throws_in_reset", "throws from Reset (test plugin)", "",
          {{"type", "throws_in_reset"}}));
}
