// Registers a type the built-ins already have, after a fresh one (which
// must not appear either).
#include "nothing_controller.h"

ORTHOLAB_PLUGIN(registrar) {
  registrar.Add(ortholab_test::NothingEntry("clash_fresh_type"));
  registrar.Add(ortholab_test::NothingEntry("impedance"));
}
