// The PD force controller of examples/python/pd_controller.py in C++
// ("cpp_pd"): the baseline the Python controller's speed is measured
// against (docs/PERFORMANCE.md, "Python controllers").
#include <ortholab/ortholab.h>

namespace {

struct PdConfig {
  double kp = 5e-6;
  double kd = 0.0;
  double stiffness_Npm = 800.0;
  std::string force_signal = "force";
  std::string actuator = "drive";
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(kp),
             {"m/N", "proportional gain", ortholab::Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(kd),
             {"m s/N", "derivative gain", ortholab::Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(stiffness_Npm),
             {"N/m", "contact stiffness for the feed-forward",
              ortholab::Range::Positive()});
    a->Visit(ORTHOLAB_NVP(force_signal), {"", "measured force channel"});
    a->Visit(ORTHOLAB_NVP(actuator), {"", "position actuator"});
  }
};

class Pd : public ortholab::ConfiguredController<PdConfig> {
 public:
  using ConfiguredController::ConfiguredController;
  void Reset(const ortholab::PlantView& plant) override {
    force_ = ortholab::BindChannel(plant, config_.force_signal, "force_signal");
    actuator_ =
        ortholab::BindActuators(plant, {config_.actuator}, "actuator")[0];
    has_last_ = false;
    error_ = 0.0;
  }
  void Compute(const ortholab::Observation& obs,
               const std::vector<double>& reference, double dt_s,
               double* ctrl) override {
    const double e = reference[0] - obs.channel(force_);
    const double de = !has_last_ || dt_s <= 0 ? 0.0 : (e - last_) / dt_s;
    last_ = e;
    has_last_ = true;
    error_ = e;
    ctrl[actuator_] =
        reference[0] / config_.stiffness_Npm + config_.kp * e + config_.kd * de;
  }
  std::vector<std::string> signal_names() const override { return {"error"}; }
  void Signals(double* out) const override { out[0] = error_; }

 private:
  int force_ = -1, actuator_ = -1;
  bool has_last_ = false;
  double last_ = 0.0, error_ = 0.0;
};

const char kMjcf[] = R"(
<mujoco>
  <option timestep="0.001" gravity="0 0 0"/>
  <worldbody>
    <body><joint name="x" type="slide" stiffness="800"/><geom size=".01" mass="1"/></body>
  </worldbody>
  <actuator><position name="drive" joint="x" kp="40000"/></actuator>
  <sensor><actuatorfrc name="force" actuator="drive"/></sensor>
</mujoco>)";

}  // namespace

ORTHOLAB_PLUGIN(registrar) {
  registrar.Add(ortholab::MakeControllerEntry<Pd, PdConfig>(
      "cpp_pd", "PD force control through a position command (C++)", kMjcf,
      {{"type", "cpp_pd"}, {"kp", 5e-6}}));
}
