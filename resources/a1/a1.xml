<!--
  Unitree A1, collision-only MJCF for hiercpg.

  Written from the robot's published facts (Unitree's a1_description URDF values as also used by
  MuJoCo Menagerie): link offsets, masses and inertias, joint ranges and the 33.5 N*m motor limit.
  Every collider is a primitive (box trunk, capsule hips/thighs/calves, sphere feet) so that
  MuJoCo Warp uses its analytic colliders. Joint and foot names follow Unitree's convention.

  Actuators are plain motors (ctrl = joint torque): hiercpg computes PD torques itself at 1 kHz.
  Robot geoms have contype=0 conaffinity=1 and terrain geoms contype=1 conaffinity=0, so the robot
  collides with the terrain and never with itself.
-->
<mujoco model="a1">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="pyramidal" iterations="10" ls_iterations="20"/>

  <default>
    <default class="a1">
      <geom contype="0" conaffinity="1" condim="3" friction="1.0 0.02 0.01" group="1" density="0" rgba="0.2 0.2 0.22 1"/>
      <joint damping="0.1" armature="0.01"/>
      <motor ctrlrange="-33.5 33.5"/>
      <default class="abduction">
        <joint axis="1 0 0" range="-0.802851 0.802851"/>
      </default>
      <default class="hip">
        <joint axis="0 1 0" range="-1.0472 4.18879"/>
      </default>
      <default class="knee">
        <joint axis="0 1 0" range="-2.69653 -0.916298"/>
      </default>
      <default class="hip_link">
        <geom type="capsule" size="0.04" fromto="0 -0.02 0 0 0.02 0"/>
      </default>
      <default class="thigh_link">
        <geom type="capsule" size="0.015" fromto="0 0 0 0 0 -0.2"/>
      </default>
      <default class="calf_link">
        <geom type="capsule" size="0.01" fromto="0 0 0 0 0 -0.2"/>
      </default>
      <default class="foot">
        <geom type="sphere" size="0.02" pos="0 0 -0.2" priority="1" friction="1.0 0.02 0.01"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="trunk" pos="0 0 0.32" childclass="a1">
      <inertial mass="4.713" pos="0.012731 0.002186 0.000515" diaginertia="0.01683993 0.056579028 0.064713601"/>
      <freejoint name="root"/>
      <geom name="trunk" type="box" size="0.1335 0.097 0.057" rgba="0.85 0.55 0.2 1"/>
      <site name="imu" pos="0 0 0"/>

      <body name="FR_hip" pos="0.183 -0.047 0">
        <inertial mass="0.696" pos="-0.003311 -0.000635 0.000031" diaginertia="0.000469246 0.00080749 0.000552929"/>
        <joint name="FR_hip_joint" class="abduction"/>
        <geom name="FR_hip" class="hip_link"/>
        <body name="FR_thigh" pos="0 -0.08505 0">
          <inertial mass="1.013" pos="-0.003237 0.022327 -0.027326" diaginertia="0.005529065 0.005139339 0.001367788"/>
          <joint name="FR_thigh_joint" class="hip"/>
          <geom name="FR_thigh" class="thigh_link"/>
          <body name="FR_calf" pos="0 0 -0.2">
            <inertial mass="0.226" pos="0.004727 0 -0.131975" diaginertia="0.00340344 0.00339393 0.0000354834"/>
            <joint name="FR_calf_joint" class="knee"/>
            <geom name="FR_calf" class="calf_link"/>
            <geom name="FR_foot" class="foot"/>
            <site name="FR_foot" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>

      <body name="FL_hip" pos="0.183 0.047 0">
        <inertial mass="0.696" pos="-0.003311 0.000635 0.000031" diaginertia="0.000469246 0.00080749 0.000552929"/>
        <joint name="FL_hip_joint" class="abduction"/>
        <geom name="FL_hip" class="hip_link"/>
        <body name="FL_thigh" pos="0 0.08505 0">
          <inertial mass="1.013" pos="-0.003237 -0.022327 -0.027326" diaginertia="0.005529065 0.005139339 0.001367788"/>
          <joint name="FL_thigh_joint" class="hip"/>
          <geom name="FL_thigh" class="thigh_link"/>
          <body name="FL_calf" pos="0 0 -0.2">
            <inertial mass="0.226" pos="0.004727 0 -0.131975" diaginertia="0.00340344 0.00339393 0.0000354834"/>
            <joint name="FL_calf_joint" class="knee"/>
            <geom name="FL_calf" class="calf_link"/>
            <geom name="FL_foot" class="foot"/>
            <site name="FL_foot" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>

      <body name="RR_hip" pos="-0.183 -0.047 0">
        <inertial mass="0.696" pos="0.003311 -0.000635 0.000031" diaginertia="0.000469246 0.00080749 0.000552929"/>
        <joint name="RR_hip_joint" class="abduction"/>
        <geom name="RR_hip" class="hip_link"/>
        <body name="RR_thigh" pos="0 -0.08505 0">
          <inertial mass="1.013" pos="-0.003237 0.022327 -0.027326" diaginertia="0.005529065 0.005139339 0.001367788"/>
          <joint name="RR_thigh_joint" class="hip"/>
          <geom name="RR_thigh" class="thigh_link"/>
          <body name="RR_calf" pos="0 0 -0.2">
            <inertial mass="0.226" pos="0.004727 0 -0.131975" diaginertia="0.00340344 0.00339393 0.0000354834"/>
            <joint name="RR_calf_joint" class="knee"/>
            <geom name="RR_calf" class="calf_link"/>
            <geom name="RR_foot" class="foot"/>
            <site name="RR_foot" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>

      <body name="RL_hip" pos="-0.183 0.047 0">
        <inertial mass="0.696" pos="0.003311 0.000635 0.000031" diaginertia="0.000469246 0.00080749 0.000552929"/>
        <joint name="RL_hip_joint" class="abduction"/>
        <geom name="RL_hip" class="hip_link"/>
        <body name="RL_thigh" pos="0 0.08505 0">
          <inertial mass="1.013" pos="-0.003237 -0.022327 -0.027326" diaginertia="0.005529065 0.005139339 0.001367788"/>
          <joint name="RL_thigh_joint" class="hip"/>
          <geom name="RL_thigh" class="thigh_link"/>
          <body name="RL_calf" pos="0 0 -0.2">
            <inertial mass="0.226" pos="0.004727 0 -0.131975" diaginertia="0.00340344 0.00339393 0.0000354834"/>
            <joint name="RL_calf_joint" class="knee"/>
            <geom name="RL_calf" class="calf_link"/>
            <geom name="RL_foot" class="foot"/>
            <site name="RL_foot" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="FR_hip" joint="FR_hip_joint" class="a1"/>
    <motor name="FR_thigh" joint="FR_thigh_joint" class="a1"/>
    <motor name="FR_calf" joint="FR_calf_joint" class="a1"/>
    <motor name="FL_hip" joint="FL_hip_joint" class="a1"/>
    <motor name="FL_thigh" joint="FL_thigh_joint" class="a1"/>
    <motor name="FL_calf" joint="FL_calf_joint" class="a1"/>
    <motor name="RR_hip" joint="RR_hip_joint" class="a1"/>
    <motor name="RR_thigh" joint="RR_thigh_joint" class="a1"/>
    <motor name="RR_calf" joint="RR_calf_joint" class="a1"/>
    <motor name="RL_hip" joint="RL_hip_joint" class="a1"/>
    <motor name="RL_thigh" joint="RL_thigh_joint" class="a1"/>
    <motor name="RL_calf" joint="RL_calf_joint" class="a1"/>
  </actuator>

  <sensor>
    <contact name="FR_foot_force" geom1="FR_foot" data="found force" reduce="netforce"/>
    <contact name="FL_foot_force" geom1="FL_foot" data="found force" reduce="netforce"/>
    <contact name="RR_foot_force" geom1="RR_foot" data="found force" reduce="netforce"/>
    <contact name="RL_foot_force" geom1="RL_foot" data="found force" reduce="netforce"/>
    <contact name="trunk_contact" body1="trunk" data="found" reduce="netforce"/>
  </sensor>
</mujoco>
