"""A child-sized 3D biped (NUSBIP-II-like) as MJCF: dimensions, masses, joints, servos and sensors.

Seed 001's mass table lost its digits, so the numbers are chosen for a plausible child-sized robot, 0.53 m
tall and 4.3 kg (NUSBIP-II is larger; its proportions are kept: thigh = shank, a heavy upper body):

| link | mass kg | size m |
| --- | --- | --- |
| torso (upper body, arms and battery lumped) | 2.2 | box 0.10 x 0.16 x 0.22, centre 0.13 above the hip line |
| pelvis | 0.40 | box 0.08 x 0.14 x 0.04 |
| hip yaw and roll links | 0.05 each | (servo brackets) |
| thigh | 0.35 | 0.12 hip pitch axis to knee |
| shank | 0.25 | 0.12 knee to ankle |
| ankle pitch link | 0.03 | |
| foot | 0.12 | sole 0.11 x 0.065, ankle 0.035 above the sole, 0.01 forward of its centre |

Body frame: x forward, y left, z up; the free body ``torso`` (pelvis geom included) has its origin at the
centre of the hip line, between the two hip joints (0.10 m apart), where the IMU site sits too.

Joints per leg (``l_`` or ``r_`` + name), in chain order, all rotations about the body's axes at zero:
hip_yaw (z), hip_roll (x), hip_pitch (y), knee (y), ankle_pitch (y), ankle_roll (x). Positive rotation is
right-handed about +z, +x, +y: a positive hip pitch swings the foot backward, a positive knee flexes (the
shank folds backward), a positive hip roll swings the foot to the left (+y). robot_agent.biped.kinematics
holds the forward and inverse kinematics of this chain.

Servo model, as in sim_field.ers7 (a DC servo): a position actuator whose torque saturates at the stall
torque, back-EMF damping stall_torque / no_load_speed on the joint, and the reflected rotor inertia as
armature. Numbers of a Dynamixel MX-64-class servo, the size such a robot carries: stall torque 6 N m,
no-load speed 6.5 rad/s, armature 0.01 kg m^2; position gain 50 N m/rad (estimate; standing, every joint
holds within 0.03 rad of its target, tests/test_biped.py).

Sensors: joint angles, a torso IMU (accelerometer, gyro: pitch and roll come from them, through
robot_agent.cpg.attitude), one touch sensor under each sole (``l_touch``, ``r_touch``), and the ground
truth (framepos, framequat) for validation only.

Contact: the soles are rubber boxes (friction 1.0) with torsional friction 0.02 m (condim 4): without
it, a flat foot pivots freely about its few contact points and every walk slowly turns.
"""

from __future__ import annotations

import math

LEGS = ("l", "r")
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
JOINT_AXES = dict(zip(LEG_JOINTS, "zxyyyx", strict=True))  # the body axis each joint turns about
HEAD_JOINTS: tuple[str, ...] = ()  # no head, no camera
FEET = LEGS  # touch sensors "<foot>_touch"
ROOT_BODY = "torso"  # the free body, which carries the IMU

HIP_WIDTH = 0.10  # m, between the two hip joints
THIGH = 0.12  # m, hip pitch axis to knee
SHANK = 0.12  # m, knee to ankle
ANKLE_HEIGHT = 0.035  # m, ankle axis above the sole
FOOT_LENGTH = 0.11  # m
FOOT_WIDTH = 0.065  # m
FOOT_FORWARD = 0.01  # m, the sole's centre ahead of the ankle
TORSO_SIZE = (0.10, 0.16, 0.22)  # m, full extents
TORSO_CENTRE_Z = 0.13  # m, above the hip line

TORSO_MASS = 2.2  # kg
PELVIS_MASS = 0.40
LINK_MASS = 0.05  # hip yaw and roll brackets
THIGH_MASS = 0.35
SHANK_MASS = 0.25
ANKLE_MASS = 0.03
FOOT_MASS = 0.12

STALL_TORQUE = 6.0  # N m
NO_LOAD_SPEED = 6.5  # rad/s
SERVO_KP = 50.0  # N m/rad
ARMATURE = 0.01  # kg m^2
CONTROL_PERIOD_S = 0.008  # joint commands every 8 ms

LIMITS_DEG = {
    "hip_yaw": (-45.0, 45.0),
    "hip_roll": (-30.0, 30.0),
    "hip_pitch": (-100.0, 40.0),
    "knee": (0.0, 140.0),
    "ankle_pitch": (-70.0, 70.0),
    "ankle_roll": (-30.0, 30.0),
}
BUILD_HEIGHT_M = THIGH + SHANK + ANKLE_HEIGHT + 0.01  # torso origin at build time, legs straight


def leg_joint_names() -> list[str]:
    """Actuated leg joints in LEGS x LEG_JOINTS order."""
    return [f"{leg}_{j}" for leg in LEGS for j in LEG_JOINTS]


def joint_limits_rad() -> dict[str, tuple[float, float]]:
    """Every actuated joint's limits in radians, by joint name."""
    return {
        f"{leg}_{j}": (math.radians(LIMITS_DEG[j][0]), math.radians(LIMITS_DEG[j][1]))
        for leg in LEGS
        for j in LEG_JOINTS
    }


def hip_y(leg: str) -> float:
    """The hip joint's y in the body frame, m: + left, - right."""
    return HIP_WIDTH / 2 if leg == "l" else -HIP_WIDTH / 2


def _joint(leg: str, name: str) -> str:
    axis = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}[JOINT_AXES[name]]
    low, high = (math.radians(v) for v in LIMITS_DEG[name])
    return f'<joint name="{leg}_{name}" axis="{axis}" range="{low:.6f} {high:.6f}" class="leg"/>'


def _leg_body(leg: str) -> str:
    """One leg: yaw, roll and pitch at the hip joint, thigh, knee, shank, ankle pitch and roll, foot."""
    sole_z = -ANKLE_HEIGHT
    fx, fy, fz = FOOT_LENGTH / 2, FOOT_WIDTH / 2, 0.006
    return f"""
<body name="{leg}_hip_yaw_link" pos="0 {hip_y(leg)} 0">
  {_joint(leg, "hip_yaw")}
  <inertial pos="0 0 0" mass="{LINK_MASS}" diaginertia="2e-5 2e-5 2e-5"/>
  <body name="{leg}_hip_roll_link">
    {_joint(leg, "hip_roll")}
    <inertial pos="0 0 0" mass="{LINK_MASS}" diaginertia="2e-5 2e-5 2e-5"/>
    <body name="{leg}_thigh">
      {_joint(leg, "hip_pitch")}
      <geom name="{leg}_thigh" type="capsule" fromto="0 0 -0.01 0 0 {-THIGH + 0.01}" size="0.025"
            mass="{THIGH_MASS}"/>
      <body name="{leg}_shank" pos="0 0 {-THIGH}">
        {_joint(leg, "knee")}
        <geom name="{leg}_shank" type="capsule" fromto="0 0 -0.01 0 0 {-SHANK + 0.015}" size="0.022"
              mass="{SHANK_MASS}"/>
        <body name="{leg}_ankle_link" pos="0 0 {-SHANK}">
          {_joint(leg, "ankle_pitch")}
          <inertial pos="0 0 0" mass="{ANKLE_MASS}" diaginertia="1e-5 1e-5 1e-5"/>
          <body name="{leg}_foot">
            {_joint(leg, "ankle_roll")}
            <geom name="{leg}_foot" type="box" pos="{FOOT_FORWARD} 0 {sole_z + fz}" size="{fx} {fy} {fz}"
                  mass="{FOOT_MASS}" class="foot"/>
            <site name="{leg}_sole" type="box" pos="{FOOT_FORWARD} 0 {sole_z + fz}"
                  size="{fx + 0.002} {fy + 0.002} {fz + 0.003}" rgba="0 0 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </body>
</body>"""


def robot_defaults() -> str:
    """MJCF default classes for the biped's joints, servos and geoms."""
    return f"""
<default class="robot">
  <geom contype="2" conaffinity="1" rgba="0.85 0.85 0.88 1" condim="3" friction="0.8 0.005 0.0001"/>
  <default class="leg">
    <joint type="hinge" limited="true" damping="{STALL_TORQUE / NO_LOAD_SPEED}" armature="{ARMATURE}"/>
    <position kp="{SERVO_KP}" forcerange="{-STALL_TORQUE} {STALL_TORQUE}" forcelimited="true"/>
  </default>
  <default class="foot">
    <geom contype="2" conaffinity="1" condim="4" friction="1.0 0.02 0.0001" rgba="0.2 0.2 0.25 1"/>
  </default>
</default>"""


def robot_body(pos: tuple[float, float, float], yaw: float) -> str:
    """The biped's worldbody MJCF: a free torso (pelvis and upper body) with two legs and the IMU site."""
    tx, ty, tz = (s / 2 for s in TORSO_SIZE)
    legs = "".join(_leg_body(leg) for leg in LEGS)
    return f"""
<body name="{ROOT_BODY}" pos="{pos[0]} {pos[1]} {pos[2]}" euler="0 0 {yaw}" childclass="robot">
  <freejoint name="root"/>
  <geom name="torso" type="box" size="{tx} {ty} {tz}" pos="0 0 {TORSO_CENTRE_Z}" mass="{TORSO_MASS}"
        rgba="0.2 0.35 0.7 1"/>
  <geom name="pelvis" type="box" size="0.04 0.07 0.02" pos="0 0 0.0" mass="{PELVIS_MASS}"/>
  <site name="imu" pos="0 0 0" size="0.005" rgba="0 0 0 0"/>
  {legs}
</body>"""


def robot_actuators() -> str:
    """A position servo per leg joint, named after its joint."""
    return "\n".join(f'<position name="{n}" joint="{n}" class="leg"/>' for n in leg_joint_names())


def robot_sensors() -> str:
    """What the biped senses (joint angles, accelerometer, gyro, sole switches), then the ground truth."""
    lines = [f'<jointpos name="{n}" joint="{n}"/>' for n in leg_joint_names()]
    lines += ['<accelerometer name="accelerometer" site="imu"/>', '<gyro name="gyro" site="imu"/>']
    lines += [f'<touch name="{leg}_touch" site="{leg}_sole"/>' for leg in LEGS]
    lines += ['<framepos name="true_position" objtype="body" objname="torso"/>']
    lines += ['<framequat name="true_orientation" objtype="body" objname="torso"/>']
    return "\n".join(lines)
