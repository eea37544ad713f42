// A PI force controller as an ortholab plugin: the position command of a
// servo is x_c = kp e + ki * integral(e), e = f_r - f (docs/extending.md).
#include <ortholab/ortholab.h>

struct PiForceConfig {
  double kp_mpN = 2e-4;   // m per N of force error
  double ki_mpNs = 4e-3;  // m per N s of integrated error
  std::string force_signal = "force";
  std::string actuator = "stage";

  template <class Archive>
  void Serialize(Archive* a) {
    using ortholab::Range;
    a->Visit(ORTHOLAB_NVP(kp_mpN),
             {"m/N", "proportional gain", Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(ki_mpNs),
             {"m/(N s)", "integral gain", Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(force_signal), {"", "measured force channel (N)"});
    a->Visit(ORTHOLAB_NVP(actuator), {"", "position servo, x_c in m"});
  }
};

class PiForce : public ortholab::ConfiguredController<PiForceConfig> {
 public:
  using ConfiguredController::ConfiguredController;
  void Reset(const ortholab::PlantView& plant) override {
    force_ = ortholab::BindChannel(plant, config_.force_signal, "force_signal");
    actuator_ =
        ortholab::BindActuators(plant, {config_.actuator}, "actuator")[0];
    integral_Ns_ = 0.0;
  }
  void Compute(const ortholab::Observation& obs,
               const std::vector<double>& reference, double dt_s,
               double* ctrl) override {
    error_N_ = reference[0] - obs.channel(force_);
    integral_Ns_ += error_N_ * dt_s;
    ctrl[actuator_] =
        config_.kp_mpN * error_N_ + config_.ki_mpNs * integral_Ns_;
  }

  std::vector<std::string> signal_names() const override { return {"error_N"}; }
  void Signals(double* out) const override { out[0] = error_N_; }

 private:
  int force_ = -1, actuator_ = -1;
  double integral_Ns_ = 0.0, error_N_ = 0.0;
};

ORTHOLAB_PLUGIN(registrar) {
  registrar.Add(ortholab::MakeControllerEntry<PiForce, PiForceConfig>(
      "pi_force", "PI force control through a position servo (example plugin)",
      R"(<mujoco><worldbody><body name="b"><joint name="x" type="slide"/>
           <geom size=".01" mass="1"/></body></worldbody>
         <tendon><fixed name="bone" stiffness="2000"><joint joint="x" coef="1"/></fixed></tendon>
         <actuator><position name="stage" joint="x" kp="20000"/></actuator>
         <sensor><actuatorfrc name="force" actuator="stage"/></sensor></mujoco>)",
      {{"type", "pi_force"}}));
}
