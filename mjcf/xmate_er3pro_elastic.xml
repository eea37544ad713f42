<!-- xmate_er3pro_elastic: mjcf/xmate_er3pro.xml with elastic joints 1 and 2
     (mjcf/README.md). Each motor (j1, j2: the encoder q1, q2, the rotor's
     armature, damping and friction) drives its link through a torsional
     spring j1_spring / j2_spring, stiffness 2e4 N m/rad by default, set with
     an environment.initial joint.stiffness setting. Everything else is the
     rigid model's. -->
<!--
  Paper B's 7-axis arm, the ROKAE xMate ER3 Pro (an SRS arm with a joint
  torque sensor in every axis), for model predictive admittance control.

  Kinematics: the paper's table (a = 0, alpha = -90 90 -90 90 -90 90 0 deg,
  d = 341.5 0 394.0 0 366.0 0 250.3 mm) read as STANDARD DH: joint i rotates
  about z_{i-1}, then d_i along z_{i-1}, then alpha_i about x_i. Body linkN is
  DH frame N-1 turned by qN about its z axis (joint jN is that z axis); the
  next body sits at (0 0 d_N) turned by alpha_N about x. Read as modified DH
  the table would make joint 1 horizontal, which the real robot's base joint
  is not. At q = 0 the arm points straight up; body `tool` is DH frame 7 (the
  flange) and its site `ee` is the end-effector point.

  Inertial parameters are estimates (the paper gives none): see
  mjcf/README.md, section xmate_er3pro.xml, for every number and its reason.
-->
<mujoco model="xmate_er3pro_elastic">
  <compiler angle="degree"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81"/>

  <visual>
    <global offwidth="1280" offheight="960"/>
  </visual>

  <default>
    <joint type="hinge" axis="0 0 1" limited="true"/>
    <geom contype="0" conaffinity="0" rgba="0.85 0.85 0.88 1"/>
    <site size="0.005" rgba="1 0.3 0.1 1" group="4"/>
    <motor gear="1" ctrllimited="true"/>
    <default class="base_joint">
      <joint damping="1.5" frictionloss="0.8" armature="0.30"/>
    </default>
    <default class="mid_joint">
      <joint damping="1.0" frictionloss="0.5" armature="0.15"/>
    </default>
    <default class="wrist_joint">
      <joint damping="0.5" frictionloss="0.3" armature="0.06"/>
    </default>
    <default class="link">
      <geom type="capsule"/>
    </default>
    <default class="knuckle">
      <geom type="cylinder" rgba="0.25 0.3 0.45 1"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.32 0.34 0.38" rgb2="0.26 0.28 0.31"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.6 -1.0 2.5" dir="-0.2 0.4 -1" directional="false"
           diffuse="0.8 0.8 0.8" specular="0.2 0.2 0.2" castshadow="true"/>
    <geom name="floor" type="plane" size="2 2 0.05" material="grid"/>
    <camera name="side" mode="fixed" pos="-1.0 -1.9 1.0"
            xyaxes="0.8396 -0.5433 0.0000 0.1302 0.2013 0.9708" fovy="45"/>

    <body name="base" pos="0 0 0">
      <inertial pos="0 0 0.05" mass="4.0" diaginertia="0.011433 0.011433 0.0162"/>
      <geom name="base_geom" type="cylinder" pos="0 0 0.05" size="0.09 0.05"
            rgba="0.25 0.3 0.45 1"/>

      <body name="link1" pos="0 0 0">
        <joint name="j1" class="base_joint" range="-170 170"/>
        <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
        <body name="link1_out">
          <joint name="j1_spring" type="hinge" axis="0 0 1" limited="false" stiffness="20000" damping="0" armature="0" frictionloss="0"/>
        <inertial pos="0 0 0.22" mass="4.0" diaginertia="0.0228 0.0228 0.0072"/>
        <geom name="link1_geom" class="link" size="0.06"
              fromto="0 0 0.10 0 0 0.3415"/>
        <site name="jt1_site"/>

        <body name="link2" pos="0 0 0.3415" euler="-90 0 0">
          <joint name="j2" class="base_joint" range="-120 120"/>
          <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
          <body name="link2_out">
            <joint name="j2_spring" type="hinge" axis="0 0 1" limited="false" stiffness="20000" damping="0" armature="0" frictionloss="0"/>
          <inertial pos="0 -0.04 0" mass="3.0"
                    diaginertia="0.0076 0.0076 0.0054"/>
          <geom name="link2_knuckle" class="knuckle" size="0.062 0.07"/>
          <geom name="link2_geom" class="link" size="0.055"
                fromto="0 0 0 0 -0.12 0"/>
          <site name="jt2_site"/>

          <body name="link3" pos="0 0 0" euler="90 0 0">
            <joint name="j3" class="mid_joint" range="-170 170"/>
            <inertial pos="0 0 0.2" mass="2.6"
                      diaginertia="0.021125 0.021125 0.00325"/>
            <geom name="link3_geom" class="link" size="0.05"
                  fromto="0 0 0.06 0 0 0.394"/>
            <site name="jt3_site"/>

            <body name="link4" pos="0 0 0.394" euler="-90 0 0">
              <joint name="j4" class="mid_joint" range="-120 120"/>
              <inertial pos="0 -0.03 0" mass="2.1"
                        diaginertia="0.0038325 0.0038325 0.002625"/>
              <geom name="link4_knuckle" class="knuckle" size="0.052 0.06"/>
              <geom name="link4_geom" class="link" size="0.048"
                    fromto="0 0 0 0 -0.10 0"/>
              <site name="jt4_site"/>

              <body name="link5" pos="0 0 0" euler="90 0 0">
                <joint name="j5" class="wrist_joint" range="-170 170"/>
                <inertial pos="0 0 0.19" mass="2.0"
                          diaginertia="0.0160125 0.0160125 0.002025"/>
                <geom name="link5_geom" class="link" size="0.045"
                      fromto="0 0 0.06 0 0 0.366"/>
                <site name="jt5_site"/>

                <body name="link6" pos="0 0 0.366" euler="-90 0 0">
                  <joint name="j6" class="wrist_joint" range="-120 120"/>
                  <inertial pos="0 -0.02 0" mass="1.6"
                            diaginertia="0.0021433 0.0021433 0.00162"/>
                  <geom name="link6_knuckle" class="knuckle"
                        size="0.047 0.05"/>
                  <geom name="link6_geom" class="link" size="0.043"
                        fromto="0 0 0 0 -0.08 0"/>
                  <site name="jt6_site"/>

                  <body name="link7" pos="0 0 0" euler="90 0 0">
                    <joint name="j7" class="wrist_joint" range="-170 170"/>
                    <inertial pos="0 0 0.12" mass="1.2"
                              diaginertia="0.00448 0.00448 0.00096"/>
                    <geom name="link7_geom" class="link" size="0.04"
                          fromto="0 0 0.05 0 0 0.235"/>
                    <geom name="flange" type="cylinder" pos="0 0 0.2453"
                          size="0.045 0.005" rgba="0.6 0.6 0.62 1"/>
                    <site name="jt7_site"/>

                    <!-- DH frame 7: the flange, with the wrist F/T sensor.
                         Massless (no inertial, massless marker) so the wrist
                         sensor reads exactly the external force at `ee`. -->
                    <body name="tool" pos="0 0 0.2503">
                      <geom name="tool_marker" type="sphere" size="0.012"
                            mass="0" rgba="0.9 0.5 0.1 1"/>
                      <site name="wrist" group="3"/>
                      <site name="ee" size="0.008" rgba="0.1 0.9 0.2 1"
                            group="3"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
          </body>
        </body>
        </body>
      </body>
    </body>

    <!-- The surgeon's intention point, moved by the experiment. -->
    <body name="intention" mocap="true" pos="0.44805 -0.30798 0.7355">
      <geom name="intention_geom" type="sphere" size="0.02" mass="0"
            rgba="0.2 0.6 1 0.4"/>
      <site name="intention_site" size="0.004" rgba="0.2 0.6 1 1"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="motor1" joint="j1" ctrlrange="-85 85"/>
    <motor name="motor2" joint="j2" ctrlrange="-85 85"/>
    <motor name="motor3" joint="j3" ctrlrange="-40 40"/>
    <motor name="motor4" joint="j4" ctrlrange="-40 40"/>
    <motor name="motor5" joint="j5" ctrlrange="-15 15"/>
    <motor name="motor6" joint="j6" ctrlrange="-15 15"/>
    <motor name="motor7" joint="j7" ctrlrange="-15 15"/>
  </actuator>

  <sensor>
    <jointpos name="q1" joint="j1"/>
    <jointpos name="q2" joint="j2"/>
    <jointpos name="q3" joint="j3"/>
    <jointpos name="q4" joint="j4"/>
    <jointpos name="q5" joint="j5"/>
    <jointpos name="q6" joint="j6"/>
    <jointpos name="q7" joint="j7"/>
    <jointvel name="qd1" joint="j1"/>
    <jointvel name="qd2" joint="j2"/>
    <jointvel name="qd3" joint="j3"/>
    <jointvel name="qd4" joint="j4"/>
    <jointvel name="qd5" joint="j5"/>
    <jointvel name="qd6" joint="j6"/>
    <jointvel name="qd7" joint="j7"/>
    <!-- Joint torque sensors: the torque the inboard link transmits to link N
         about joint N's axis is channel jtN_z. -->
    <torque name="jt1" site="jt1_site"/>
    <torque name="jt2" site="jt2_site"/>
    <torque name="jt3" site="jt3_site"/>
    <torque name="jt4" site="jt4_site"/>
    <torque name="jt5" site="jt5_site"/>
    <torque name="jt6" site="jt6_site"/>
    <torque name="jt7" site="jt7_site"/>
    <force name="wrist_force" site="wrist"/>
    <torque name="wrist_torque" site="wrist"/>
    <!-- World positions of the end effector and of the hand's intention
         point, for paper B's path figure and the constraint metrics. -->
    <framepos name="ee_pos" objtype="site" objname="ee"/>
    <framepos name="intention_pos" objtype="site" objname="intention_site"/>
  </sensor>
</mujoco>
