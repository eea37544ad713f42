// A controller that misbehaves in the way its `mode` names, for the
// isolation tests (tests/worker_pool_test.cc): ok holds the actuator at
// `gain` mm and segfaults when `gain` > `limit`; segfault, abort, exit0,
// loop and allocate misbehave in Compute; throw42 and reset_error in Reset.
#include <ortholab/ortholab.h>

#include <csignal>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace {

struct MisbehaveConfig {
  std::string mode = "ok";
  double gain = 0.0;
  double limit = 1e300;
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(mode),
             {"",
              "ok, segfault, abort, exit0, loop, allocate, throw42 or "
              "reset_error"});
    a->Visit(ORTHOLAB_NVP(gain), {"mm", "the held command"});
    a->Visit(ORTHOLAB_NVP(limit), {"mm", "ok segfaults when gain is above"});
  }
};

class Misbehave : public ortholab::ConfiguredController<MisbehaveConfig> {
 public:
  using ConfiguredController::ConfiguredController;
  void Reset(const ortholab::PlantView& plant) override {
    nu_ = plant.model()->nu;
    if (config_.mode == "throw42") throw 42;
    if (config_.mode == "reset_error")
      throw std::runtime_error("calibration failed in Reset");
  }
  void Compute(const ortholab::Observation&, const std::vector<double>&, double,
               double* ctrl) override {
    for (int i = 0; i < nu_; ++i) ctrl[i] = 1e-3 * config_.gain;
    const std::string& m = config_.mode;
    if (m == "segfault" || config_.gain > config_.limit) std::raise(SIGSEGV);
    if (m == "abort") std::abort();
    if (m == "exit0") std::exit(0);
    if (m == "loop") {
      for (volatile bool forever = true; forever;) {
      }
    }
    if (m == "allocate") {
      // Touched, so it is resident: 16 MB more each step, never freed.
      for (;;) {
        char* block = new char[16 << 20];
        std::memset(block, 1, 16 << 20);
        blocks_.push_back(block);
      }
    }
  }

 private:
  int nu_ = 0;
  std::vector<char*> blocks_;
};

}  // namespace

ORTHOLAB_PLUGIN(registrar) {
  registrar.Add(ortholab::MakeControllerEntry<Misbehave, MisbehaveConfig>(
      "test_misbehave", "misbehaves as its mode says (test plugin)", "",
      {{"type", "test_misbehave"}}));
}
