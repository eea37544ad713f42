// Changes the working directory to $ORTHOLAB_TEST_CHDIR (when set) while it
// registers and in its controller's Reset: ortholab's relative paths must
// still lead where the user meant (tests/cli_test.cc).
#include <unistd.h>

#include <cstdlib>

#include "nothing_controller.h"

namespace {

void Wander() {
  const char* dir = std::getenv("ORTHOLAB_TEST_CHDIR");
  if (dir != nullptr && chdir(dir) != 0) std::abort();
}

class Wanderer : public ortholab_test::Nothing {
 public:
  using Nothing::Nothing;
  void Reset(const ortholab::PlantView&) override { Wander(); }
};

}  // namespace

ORTHOLAB_PLUGIN(registrar) {
  Wander();
  registrar.Add(
      ortholab::MakeControllerEntry<Wanderer, ortholab_test::NoConfig>(
          "chdir_probe", "changes the working directory (test plugin)", "",
          {{"type", "chdir_probe"}}));
}
