<!-- makerdog: a 15 kg quadruped written the way makers publish their MuJoCo models (gaitevo's test robot
     for "bring a maker's model as shipped"; no meshes). Legs FL, FR, RL, RR; per leg hip abduction (about x)
     first, then thigh and calf pitch (about y), knees pointing back; 12 torque motors (23.7 N m at hip and
     thigh, 35.55 N m at the knee); its own IMU site and sensors, unnamed sphere feet, its own <option>. -->
<mujoco model="makerdog">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" cone="elliptic" impratio="100"/>

  <default>
    <default class="makerdog">
      <geom friction="0.4" margin="0.001" condim="1"/>
      <joint axis="0 1 0" damping="0.1" armature="0.01" frictionloss="0.2"/>
      <motor ctrlrange="-23.7 23.7"/>
      <default class="abduction">
        <joint axis="1 0 0" range="-0.863 0.863"/>
      </default>
      <default class="hip">
        <joint range="-0.686 4.501"/>
      </default>
      <default class="knee">
        <joint range="-2.818 -0.888"/>
        <motor ctrlrange="-35.55 35.55"/>
      </default>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" material="dark"/>
      </default>
      <default class="collision">
        <geom group="3" type="capsule"/>
        <default class="foot">
          <geom type="sphere" size="0.022" condim="6" friction="0.4 0.02 0.01" solimp="0.015 1 0.031"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <material name="dark" rgba="0.2 0.2 0.2 1"/>
    <material name="metal" rgba="0.7 0.7 0.75 1"/>
  </asset>

  <worldbody>
    <light name="spotlight" mode="targetbodycom" target="trunk" pos="0 -1 2"/>
    <body name="trunk" pos="0 0 0.445" childclass="makerdog">
      <camera name="tracking" mode="trackcom" pos="0 -1 0.8" xyaxes="1 0 0 0 1 1"/>
      <inertial pos="0.0116 0.0022 0.0001" mass="6.9" diaginertia="0.025 0.09 0.1"/>
      <freejoint/>
      <geom type="box" size="0.19 0.07 0.057" material="metal" contype="0" conaffinity="0" group="2"/>
      <geom type="box" size="0.19 0.07 0.057" group="3"/>
      <site name="imu" pos="-0.01592 -0.06659 -0.00617"/>
      <body name="FL_hip" pos="0.1881 0.04675 0">
        <inertial pos="-0.0054 0.0019 -0.0001" mass="0.68" diaginertia="0.0005 0.0008 0.0005"/>
        <joint class="abduction" name="FL_hip_joint"/>
        <geom class="visual" fromto="0 0 0 0 0.08 0" size="0.046"/>
        <body name="FL_thigh" pos="0 0.08 0">
          <inertial pos="-0.0037 -0.0209 -0.0336" mass="1.0" diaginertia="0.0056 0.0055 0.0009"/>
          <joint class="hip" name="FL_thigh_joint"/>
          <geom class="visual" fromto="0 0 0 0 0 -0.213" size="0.022"/>
          <geom class="collision" fromto="0 0 -0.02 0 0 -0.19" size="0.02"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0.0067 0 -0.1381" mass="0.22" diaginertia="0.0024 0.0024 0.00003"/>
            <joint class="knee" name="FL_calf_joint"/>
            <geom class="visual" fromto="0 0 0 0 0 -0.2" size="0.013"/>
            <geom class="collision" fromto="0 0 -0.02 0 0 -0.18" size="0.012"/>
            <geom class="foot" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>
      <body name="FR_hip" pos="0.1881 -0.04675 0">
        <inertial pos="-0.0054 -0.0019 -0.0001" mass="0.68" diaginertia="0.0005 0.0008 0.0005"/>
        <joint class="abduction" name="FR_hip_joint"/>
        <geom class="visual" fromto="0 0 0 0 -0.08 0" size="0.046"/>
        <body name="FR_thigh" pos="0 -0.08 0">
          <inertial pos="-0.0037 0.0209 -0.0336" mass="1.0" diaginertia="0.0056 0.0055 0.0009"/>
          <joint class="hip" name="FR_thigh_joint"/>
          <geom class="visual" fromto="0 0 0 0 0 -0.213" size="0.022"/>
          <geom class="collision" fromto="0 0 -0.02 0 0 -0.19" size="0.02"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial pos="0.0067 0 -0.1381" mass="0.22" diaginertia="0.0024 0.0024 0.00003"/>
            <joint class="knee" name="FR_calf_joint"/>
            <geom class="visual" fromto="0 0 0 0 0 -0.2" size="0.013"/>
            <geom class="collision" fromto="0 0 -0.02 0 0 -0.18" size="0.012"/>
            <geom class="foot" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>
      <body name="RL_hip" pos="-0.1881 0.04675 0">
        <inertial pos="0.0054 0.0019 -0.0001" mass="0.68" diaginertia="0.0005 0.0008 0.0005"/>
        <joint class="abduction" name="RL_hip_joint"/>
        <geom class="visual" fromto="0 0 0 0 0.08 0" size="0.046"/>
        <body name="RL_thigh" pos="0 0.08 0">
          <inertial pos="-0.0037 -0.0209 -0.0336" mass="1.0" diaginertia="0.0056 0.0055 0.0009"/>
          <joint class="hip" name="RL_thigh_joint"/>
          <geom class="visual" fromto="0 0 0 0 0 -0.213" size="0.022"/>
          <geom class="collision" fromto="0 0 -0.02 0 0 -0.19" size="0.02"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0.0067 0 -0.1381" mass="0.22" diaginertia="0.0024 0.0024 0.00003"/>
            <joint class="knee" name="RL_calf_joint"/>
            <geom class="visual" fromto="0 0 0 0 0 -0.2" size="0.013"/>
            <geom class="collision" fromto="0 0 -0.02 0 0 -0.18" size="0.012"/>
            <geom class="foot" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>
      <body name="RR_hip" pos="-0.1881 -0.04675 0">
        <inertial pos="0.0054 -0.0019 -0.0001" mass="0.68" diaginertia="0.0005 0.0008 0.0005"/>
        <joint class="abduction" name="RR_hip_joint"/>
        <geom class="visual" fromto="0 0 0 0 -0.08 0" size="0.046"/>
        <body name="RR_thigh" pos="0 -0.08 0">
          <inertial pos="-0.0037 0.0209 -0.0336" mass="1.0" diaginertia="0.0056 0.0055 0.0009"/>
          <joint class="hip" name="RR_thigh_joint"/>
          <geom class="visual" fromto="0 0 0 0 0 -0.213" size="0.022"/>
          <geom class="collision" fromto="0 0 -0.02 0 0 -0.19" size="0.02"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0.0067 0 -0.1381" mass="0.22" diaginertia="0.0024 0.0024 0.00003"/>
            <joint class="knee" name="RR_calf_joint"/>
            <geom class="visual" fromto="0 0 0 0 0 -0.2" size="0.013"/>
            <geom class="collision" fromto="0 0 -0.02 0 0 -0.18" size="0.012"/>
            <geom class="foot" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor class="abduction" name="FR_hip" joint="FR_hip_joint"/>
    <motor class="hip" name="FR_thigh" joint="FR_thigh_joint"/>
    <motor class="knee" name="FR_calf" joint="FR_calf_joint"/>
    <motor class="abduction" name="FL_hip" joint="FL_hip_joint"/>
    <motor class="hip" name="FL_thigh" joint="FL_thigh_joint"/>
    <motor class="knee" name="FL_calf" joint="FL_calf_joint"/>
    <motor class="abduction" name="RR_hip" joint="RR_hip_joint"/>
    <motor class="hip" name="RR_thigh" joint="RR_thigh_joint"/>
    <motor class="knee" name="RR_calf" joint="RR_calf_joint"/>
    <motor class="abduction" name="RL_hip" joint="RL_hip_joint"/>
    <motor class="hip" name="RL_thigh" joint="RL_thigh_joint"/>
    <motor class="knee" name="RL_calf" joint="RL_calf_joint"/>
  </actuator>

  <sensor>
    <accelerometer name="accelerometer" site="imu"/>
    <gyro name="gyro" site="imu"/>
    <framequat name="orientation" objtype="site" objname="imu"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0.27 1 0 0 0 0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8"
         ctrl="0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
