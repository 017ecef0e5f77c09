<!-- bigdog: a 13.2 kg quadruped of the Unitree A1 / Go1 class, for gaitevo's "bring your own quadruped".
     Per leg: hip abduction (about x) first, then thigh pitch and calf pitch (about y), knees pointing back;
     torque motors (<motor>, 33.5 N m peak) driven by the agent's PD loop. Trunk 0.44 x 0.18 x 0.11 m, 5 kg;
     hips 0.38 m apart fore-aft, 0.12 m across, thighs 0.08 m outward of them; thigh and calf 0.22 m. -->
<mujoco model="bigdog">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="bigdog">
      <geom contype="2" conaffinity="1" condim="3" friction="0.8 0.005 0.0001" rgba="0.55 0.57 0.6 1"/>
      <!-- reflected rotor inertia and back-EMF damping of a geared motor -->
      <joint type="hinge" armature="0.02" damping="1.0"/>
      <motor ctrlrange="-33.5 33.5" gear="1"/>
      <default class="foot">
        <geom type="sphere" size="0.022" mass="0.05" friction="1.0 0.005 0.0001" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="trunk" childclass="bigdog">
      <freejoint name="root"/>
      <geom name="trunk" type="box" size="0.22 0.09 0.055" mass="5.0"/>
      <body name="lf_hip" pos="0.19 0.06 0">
        <joint name="lf_abduction" axis="1 0 0" range="-0.8 0.8"/>
        <geom type="capsule" fromto="0 0 0 0 0.08 0" size="0.04" mass="0.7"/>
        <body name="lf_thigh" pos="0 0.08 0">
          <joint name="lf_thigh" axis="0 1 0" range="-1.0 2.6"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.22" size="0.025" mass="1.0"/>
          <body name="lf_calf" pos="0 0 -0.22">
            <joint name="lf_knee" axis="0 1 0" range="-2.7 -0.6"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.015" mass="0.3"/>
            <geom name="lf_foot" class="foot" pos="0 0 -0.22"/>
          </body>
        </body>
      </body>
      <body name="rf_hip" pos="0.19 -0.06 0">
        <joint name="rf_abduction" axis="1 0 0" range="-0.8 0.8"/>
        <geom type="capsule" fromto="0 0 0 0 -0.08 0" size="0.04" mass="0.7"/>
        <body name="rf_thigh" pos="0 -0.08 0">
          <joint name="rf_thigh" axis="0 1 0" range="-1.0 2.6"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.22" size="0.025" mass="1.0"/>
          <body name="rf_calf" pos="0 0 -0.22">
            <joint name="rf_knee" axis="0 1 0" range="-2.7 -0.6"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.015" mass="0.3"/>
            <geom name="rf_foot" class="foot" pos="0 0 -0.22"/>
          </body>
        </body>
      </body>
      <body name="lh_hip" pos="-0.19 0.06 0">
        <joint name="lh_abduction" axis="1 0 0" range="-0.8 0.8"/>
        <geom type="capsule" fromto="0 0 0 0 0.08 0" size="0.04" mass="0.7"/>
        <body name="lh_thigh" pos="0 0.08 0">
          <joint name="lh_thigh" axis="0 1 0" range="-1.0 2.6"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.22" size="0.025" mass="1.0"/>
          <body name="lh_calf" pos="0 0 -0.22">
            <joint name="lh_knee" axis="0 1 0" range="-2.7 -0.6"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.015" mass="0.3"/>
            <geom name="lh_foot" class="foot" pos="0 0 -0.22"/>
          </body>
        </body>
      </body>
      <body name="rh_hip" pos="-0.19 -0.06 0">
        <joint name="rh_abduction" axis="1 0 0" range="-0.8 0.8"/>
        <geom type="capsule" fromto="0 0 0 0 -0.08 0" size="0.04" mass="0.7"/>
        <body name="rh_thigh" pos="0 -0.08 0">
          <joint name="rh_thigh" axis="0 1 0" range="-1.0 2.6"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.22" size="0.025" mass="1.0"/>
          <body name="rh_calf" pos="0 0 -0.22">
            <joint name="rh_knee" axis="0 1 0" range="-2.7 -0.6"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.015" mass="0.3"/>
            <geom name="rh_foot" class="foot" pos="0 0 -0.22"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="lf_abduction" joint="lf_abduction" class="bigdog"/>
    <motor name="lf_thigh" joint="lf_thigh" class="bigdog"/>
    <motor name="lf_knee" joint="lf_knee" class="bigdog"/>
    <motor name="rf_abduction" joint="rf_abduction" class="bigdog"/>
    <motor name="rf_thigh" joint="rf_thigh" class="bigdog"/>
    <motor name="rf_knee" joint="rf_knee" class="bigdog"/>
    <motor name="lh_abduction" joint="lh_abduction" class="bigdog"/>
    <motor name="lh_thigh" joint="lh_thigh" class="bigdog"/>
    <motor name="lh_knee" joint="lh_knee" class="bigdog"/>
    <motor name="rh_abduction" joint="rh_abduction" class="bigdog"/>
    <motor name="rh_thigh" joint="rh_thigh" class="bigdog"/>
    <motor name="rh_knee" joint="rh_knee" class="bigdog"/>
  </actuator>
</mujoco>
