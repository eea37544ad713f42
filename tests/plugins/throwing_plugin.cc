// Fails while registering, after adding one type (which must not appear).
#include <stdexcept>

#include "nothing_controller.h"

ORTHOLAB_PLUGIN(registrar) {
  registrar.Add(ortholab_test::NothingEntry("throwing_first"));
  throw std::runtime_error("calibration table missing");
}
