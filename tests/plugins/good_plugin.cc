// A test plugin with two controllers, built against the public headers only.
#include <ortholab/ortholab.h>

namespace {

// A carriage on a stiff position servo pressing a spring (joint stiffness).
const char kMjcf[] = R"(
<mujoco>
  <option timestep="0.001" gravity="0 0 0"/>
  <worldbody>
    <body><joint name="x" type="slide" stiffness="800"/><geom size=".01" mass="1"/></body>
  </worldbody>
  <actuator><position name="drive" joint="x" kp="40000"/></actuator>
  <sensor><actuatorfrc name="force" actuator="drive"/></sensor>
</mujoco>)";

// x_c = x_c + gain * (f_r - f) dt: an integral force controller.
struct TestGainConfig {
  double gain_mpNs = 1e-3;
  std::string force_signal = "force";
  std::string actuator = "drive";
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(gain_mpNs),
             {"m/(N s)", "integral gain", ortholab::Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(force_signal), {"", "measured force channel"});
    a->Visit(ORTHOLAB_NVP(actuator), {"", "position actuator"});
  }
};

class TestGain : public ortholab::ConfiguredController<TestGainConfig> {
 public:
  using ConfiguredController::ConfiguredController;
  void Reset(const ortholab::PlantView& plant) override {
    force_ = ortholab::BindChannel(plant, config_.force_signal, "force_signal");
    actuator_ =
        ortholab::BindActuators(plant, {config_.actuator}, "actuator")[0];
    x_c_m_ = 0.0;
  }
  void Compute(const ortholab::Observation& obs,
               const std::vector<double>& reference, double dt_s,
               double* ctrl) override {
    x_c_m_ += config_.gain_mpNs * (reference[0] - obs.channel(force_)) * dt_s;
    ctrl[actuator_] = x_c_m_;
  }
  std::vector<std::string> signal_names() const override { return {"x_c"}; }
  void Signals(double* out) const override { out[0] = x_c_m_; }

 private:
  int force_ = -1, actuator_ = -1;
  double x_c_m_ = 0.0;
};

// Holds the actuator at a fixed command.
struct TestHoldConfig {
  double command_m = 0.0;
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(command_m), {"m", "the constant command"});
  }
};

class TestHold : public ortholab::ConfiguredController<TestHoldConfig> {
 public:
  using ConfiguredController::ConfiguredController;
  void Reset(const ortholab::PlantView& plant) override {
    nu_ = plant.model()->nu;
  }
  void Compute(const ortholab::Observation&, const std::vector<double>&, double,
               double* ctrl) override {
    for (int i = 0; i < nu_; ++i) ctrl[i] = config_.command_m;
  }

 private:
  int nu_ = 0;
};

}  // namespace

ORTHOLAB_PLUGIN(registrar) {
  registrar.Add(ortholab::MakeControllerEntry<TestGain, TestGainConfig>(
      "test_gain", "integral force controller (test plugin)", kMjcf,
      {{"type", "test_gain"}, {"gain_mpNs", 2e-3}}));
  registrar.Add(ortholab::MakeControllerEntry<TestHold, TestHoldConfig>(
      "test_hold", "constant command (test plugin)", kMjcf,
      {{"type", "test_hold"}}));
}
