// Fuzz target: an MJCF file as a run's identity reads it (ListModelFiles:
// its includes, expanded as MuJoCo 2.2.2 does, and its asset files), beside
// a fixed include and a file that includes the model back. Property: a
// malformed model (or a file included twice, a cycle) is an InputError; an
// accepted one lists itself first.
#include <string>
#include <vector>

#include "fuzz_util.h"
#include "report/identity.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ortholab;
  static const bool fixed = [] {
    const std::string part =
        "<mujoco><asset><mesh file=\"a.stl\"/></asset></mujoco>";
    const std::string back = "<mujoco><include file=\"model.xml\"/></mujoco>";
    fuzz::WriteInput("m/part.xml",
                     reinterpret_cast<const uint8_t*>(part.data()),
                     part.size());
    fuzz::WriteInput("m/back.xml",
                     reinterpret_cast<const uint8_t*>(back.data()),
                     back.size());
    return true;
  }();
  (void)fixed;
  const std::string model = fuzz::WriteInput("m/model.xml", data, size);
  fuzz::ExpectOnlyInputErrors([&] {
    const std::vector<ModelFile> files = ListModelFiles(model);
    fuzz::Require(!files.empty() && files[0].path == model,
                  "the model is listed first");
  });
  return 0;
}
