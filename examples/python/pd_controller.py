"""A PD force controller in Python: the position command of a position
servo is the spring's feed-forward plus PD on the force error,
u = f_ref / k + kp e + kd de/dt with e = f_ref - f.

Run it on spring_1dof (docs/extending.md, "Python controllers"):

    ortholab run examples/python/pd_step.json
    ortholab controllers py_pd --check --plugin examples/python/pd_controller.py
"""

from ortholab.controller import Controller, Field


class PD(Controller):
    """PD force control through a position command (Python)"""

    type = "py_pd"
    kp = Field(5e-6, unit="m/N", min=0, doc="proportional gain")
    kd = Field(0.0, unit="m s/N", min=0, doc="derivative gain")
    stiffness_Npm = Field(800.0, unit="N/m", min=0, min_exclusive=True,
                          doc="contact stiffness for the feed-forward")
    force_signal = Field("force", doc="measured force channel")
    actuator = Field("drive", doc="position actuator")
    signal_names = ("error",)
    # The contract test's model (MJCF text, or a file beside this one).
    example_mjcf = """
<mujoco>
  <option timestep="0.001" gravity="0 0 0"/>
  <worldbody>
    <body><joint name="x" type="slide" stiffness="800"/>
      <geom size=".01" mass="1"/></body>
  </worldbody>
  <actuator><position name="drive" joint="x" kp="40000"/></actuator>
  <sensor><actuatorfrc name="force" actuator="drive"/></sensor>
</mujoco>"""
    example_config = {"kp": 5e-6}

    def reset(self, plant):
        self.f = plant.channel(self.force_signal, "force_signal")
        self.u = plant.actuator(self.actuator, "actuator")
        self.last_error = None
        self.error = 0.0

    def compute(self, obs, reference, dt, ctrl):
        e = reference[0] - obs[self.f]
        de = 0.0 if self.last_error is None or dt <= 0 else (
            e - self.last_error) / dt
        self.last_error = e
        self.error = e
        ctrl[self.u] = (reference[0] / self.stiffness_Npm + self.kp * e +
                        self.kd * de)

    def signals(self, out):
        out[0] = self.error
