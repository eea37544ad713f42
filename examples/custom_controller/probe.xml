<mujoco model="probe_stage">
  <!-- A linear stage presses a probe onto a bone modelled as a spring
       (f = k z, k = 3000 N/m, z > 0 compresses it), driven by a stiff PD
       position servo (kp = 30000 N/m, kv = 600 N s/m). -->
  <option timestep="0.001" gravity="0 0 0"/>
  <worldbody>
    <body name="stage">
      <joint name="z" type="slide" axis="0 0 1" damping="20" limited="true"
             range="-0.05 0.05"/>
      <geom type="cylinder" size="0.01 0.04" mass="0.5"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="bone" stiffness="3000" springlength="0">
      <joint joint="z" coef="1"/>
    </fixed>
  </tendon>
  <actuator>
    <general name="stage" joint="z" gainprm="30000" biastype="affine"
             biasprm="0 -30000 -600" ctrllimited="true" ctrlrange="-0.05 0.05"/>
  </actuator>
  <sensor>
    <actuatorfrc name="servo_force" actuator="stage"/>
    <jointpos name="z" joint="z"/>
  </sensor>
</mujoco>
