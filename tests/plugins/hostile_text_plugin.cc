// Controllers whose exceptions carry hostile text (terminal escapes,
// newlines, bytes that are not UTF-8, kilobytes of it): from their config
// reader, Reset and Compute. ortholab must pass it on as one bounded line
// (tests/cli_test.cc).
#include <stdexcept>
#include <string>

#include "nothing_controller.h"

namespace {

std::string Hostile(const std::string& where) {
  return where + " failed\n\x1b[2J\x1b]0;owned\x07\r\xff" +
         std::string(4000, 'z');
}

class HostileReset : public ortholab_test::Nothing {
 public:
  using Nothing::Nothing;
  void Reset(const ortholab::PlantView&) override {
    throw ortholab::InputError("", "gain\n", Hostile("reset"));
  }
};

class HostileCompute : public ortholab_test::Nothing {
 public:
  using Nothing::Nothing;
  void Compute(const ortholab::Observation&, const std::vector<double>&, double,
               double*) override {
    throw std::runtime_error(Hostile("compute"));
  }
};

}  // namespace

ORTHOLAB_PLUGIN(registrar) {
  using ortholab_test::NoConfig;
  ortholab::ControllerEntry config =
      ortholab_test::NothingEntry("hostile_config");
  config.read = [](ortholab::JsonReader&)
      -> std::shared_ptr<const ortholab::ControllerConfig> {
    throw ortholab::InputError("", "gain\x1b[31m", Hostile("config"));
  };
  registrar.Add(config);
  registrar.Add(ortholab::MakeControllerEntry<HostileReset, NoConfig>(
      "hostile_reset", "throws hostile text in Reset (test plugin)", "",
      {{"type", "hostile_reset"}}));
  registrar.Add(ortholab::MakeControllerEntry<HostileCompute, NoConfig>(
      "hostile_compute", "throws hostile text in Compute (test plugin)", "",
      {{"type", "hostile_compute"}}));
}
