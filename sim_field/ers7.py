"""An ERS-7-like quadruped as MJCF (sim_field/robots/ers7.xml): dimensions, masses, joints, servos, camera.

Body frame: x forward, y left, z up, origin at the centre of the four leg roots. Every number below is from
docs/facts.md ("Sony Aibo ERS-7": Sony's ERS-7 model information) except where marked as an estimate.

Joint conventions (the walk engines need none of them: their IK reads the axes from the model; see
robot_agent.kinematics):
- J1 (``*_j1``, shoulder/hip pitch): positive swings the foot forward.
- J2 (``*_j2``, abduction): positive swings the foot outward (away from the body's centre line).
- J3 (``*_j3``, knee): positive flexes. Front knees (elbows) point backward, rear knees forward, as on a dog.

Servo model (a DC servo, not a bare force limit): a position actuator whose drive torque saturates at the
stall torque, plus back-EMF damping ``stall_torque / no_load_speed`` on the joint, so a joint at full drive
cannot turn faster than the no-load speed, whatever the gait asks. The numbers:
- no-load speed 5 rad/s (docs/facts.md, "Simulating the robot in MuJoCo"; a typical 0.2 s/60 degree
  micro servo);
- stall torque 0.6 N m (estimate: holding the 1.6 kg body on four legs in a crouch needs about
  0.25 N m at the shoulder; a servo with a margin of 2-3 on that);
- armature 0.003 kg m^2 (reflected rotor inertia; docs/facts.md: without it the light links jitter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

LEGS = ("lf", "rf", "lh", "rh")  # left/right, fore/hind
LEG_JOINTS = ("j1", "j2", "j3")
HEAD_JOINTS = ("neck_tilt", "head_pan", "head_tilt")

SHOULDER_TO_HIP = 0.130  # m, docs/facts.md
BODY_WIDTH = 0.134  # m, between the left and right leg roots
UPPER_LEG = 0.0695  # m
LOWER_LEG_FRONT = 0.077  # m, elbow to foot centre
LOWER_LEG_REAR = 0.083  # m, knee to foot centre
FOOT_RADIUS = 0.011  # m, rubber paw ball (estimate)

TORSO_MASS = 0.95  # kg (estimate; total about 1.6 kg)
HEAD_MASS = 0.17
UPPER_LEG_MASS = 0.06
LOWER_LEG_MASS = 0.045

STALL_TORQUE = 1.0  # N m, leg servos (estimate, see module docstring)
NO_LOAD_SPEED = 5.0  # rad/s, docs/facts.md
SERVO_KP = 12.0  # N m/rad, position gain before saturation
ARMATURE = 0.002  # kg m^2
HEAD_STALL_TORQUE = 0.3  # N m

# Joint limits in degrees (docs/facts.md). J1 uses the range both sides share in our mirrored convention.
J1_LIMIT_DEG = (-115.0, 115.0)
J2_LIMIT_DEG = (-10.0, 88.0)
J3_LIMIT_DEG = (-25.0, 122.0)
NECK_TILT_LIMIT_DEG = (-75.0, 0.0)
HEAD_PAN_LIMIT_DEG = (-88.0, 88.0)
HEAD_TILT_LIMIT_DEG = (-15.0, 45.0)

# Head chain (body frame, m): the neck tilt joint, the pan joint above it, and the camera in the head.
# Tilt joints turn about -y, so a negative neck tilt looks down and a positive head tilt looks up.
NECK_POS = (SHOULDER_TO_HIP / 2 + 0.03, 0.0, 0.045)
PAN_OFFSET = (0.0, 0.0, 0.06)  # from the neck tilt joint to the pan and head tilt joints
CAMERA_OFFSET = (0.065, 0.0, 0.0)  # from the head tilt joint to the camera
CAMERA_FOVY_DEG = 45.2  # vertical field of view; 56.9 degrees across at 208 x 160
CAMERA_WIDTH = 208
CAMERA_HEIGHT = 160
CONTROL_PERIOD_S = 0.008  # the ERS-7 takes joint commands every 8 ms


@dataclass(frozen=True)
class LegGeometry:
    """One leg: where its root (J1) sits in the body frame and the signs that mirror the joint axes."""

    name: str
    root: tuple[float, float, float]
    upper: float
    lower: float
    side: float  # +1 left, -1 right: sign of J2's axis about x
    knee: float  # -1 front (flexion swings the foot forward), +1 rear: sign of J3's axis about y


def _leg(name: str) -> LegGeometry:
    front = name[1] == "f"
    side = 1.0 if name[0] == "l" else -1.0
    x = SHOULDER_TO_HIP / 2 if front else -SHOULDER_TO_HIP / 2
    return LegGeometry(
        name=name,
        root=(x, side * BODY_WIDTH / 2, 0.0),
        upper=UPPER_LEG,
        lower=LOWER_LEG_FRONT if front else LOWER_LEG_REAR,
        side=side,
        knee=-1.0 if front else 1.0,
    )


LEG_GEOMETRY = {name: _leg(name) for name in LEGS}


def joint_limits_rad() -> dict[str, tuple[float, float]]:
    """Every actuated joint's limits in radians, by joint name."""
    out = {}
    for leg in LEGS:
        for j, lim in zip(LEG_JOINTS, (J1_LIMIT_DEG, J2_LIMIT_DEG, J3_LIMIT_DEG), strict=True):
            out[f"{leg}_{j}"] = (math.radians(lim[0]), math.radians(lim[1]))
    for j, lim in zip(
        HEAD_JOINTS, (NECK_TILT_LIMIT_DEG, HEAD_PAN_LIMIT_DEG, HEAD_TILT_LIMIT_DEG), strict=True
    ):
        out[j] = (math.radians(lim[0]), math.radians(lim[1]))
    return out


def _range(lim_deg: tuple[float, float]) -> str:
    """A joint range in radians (the model compiles with angle="radian")."""
    return f"{math.radians(lim_deg[0]):.6f} {math.radians(lim_deg[1]):.6f}"


def _vec(v: tuple[float, float, float]) -> str:
    return f"{v[0]} {v[1]} {v[2]}"


def _leg_body(g: LegGeometry) -> str:
    """MJCF for one leg: J1 pitch, J2 abduction, upper leg, J3 knee, lower leg and foot ball."""
    n = g.name
    x, y, z = g.root
    foot_z = -g.lower
    return f"""
<body name="{n}_upper" pos="{x} {y} {z}">
  <joint name="{n}_j1" axis="0 -1 0" range="{_range(J1_LIMIT_DEG)}" class="leg"/>
  <joint name="{n}_j2" axis="{g.side} 0 0" range="{_range(J2_LIMIT_DEG)}" class="leg"/>
  <geom name="{n}_upper" type="capsule" fromto="0 0 0 0 0 {-g.upper}" size="0.012" mass="{UPPER_LEG_MASS}"
        class="robot"/>
  <body name="{n}_lower" pos="0 0 {-g.upper}">
    <joint name="{n}_j3" axis="0 {g.knee} 0" range="{_range(J3_LIMIT_DEG)}" class="leg"/>
    <geom name="{n}_lower" type="capsule" fromto="0 0 0 0 0 {foot_z + FOOT_RADIUS}" size="0.009"
          mass="{LOWER_LEG_MASS}" class="robot"/>
    <geom name="{n}_foot" type="sphere" pos="0 0 {foot_z}" size="{FOOT_RADIUS}" mass="0.005" class="foot"/>
  </body>
</body>"""


def robot_defaults() -> str:
    """MJCF default classes for the robot's joints and geoms."""
    damping = STALL_TORQUE / NO_LOAD_SPEED
    head_damping = HEAD_STALL_TORQUE / NO_LOAD_SPEED
    return f"""
<default class="robot">
  <geom contype="2" conaffinity="1" rgba="0.28 0.28 0.30 1" condim="3" friction="0.6 0.005 0.0001"/>
  <default class="leg">
    <joint type="hinge" limited="true" damping="{damping}" armature="{ARMATURE}"/>
    <position kp="{SERVO_KP}" forcerange="{-STALL_TORQUE} {STALL_TORQUE}" forcelimited="true"/>
  </default>
  <default class="head">
    <joint type="hinge" limited="true" damping="{head_damping}" armature="{ARMATURE}"/>
    <position kp="{SERVO_KP / 2}" forcerange="{-HEAD_STALL_TORQUE} {HEAD_STALL_TORQUE}" forcelimited="true"/>
  </default>
  <default class="foot">
    <geom contype="2" conaffinity="1" condim="3" friction="1.0 0.005 0.0001" rgba="0.15 0.15 0.15 1"/>
  </default>
</default>"""


def robot_body() -> str:
    """The robot's worldbody MJCF: a free torso with four legs and the head with its camera."""
    legs = "".join(_leg_body(LEG_GEOMETRY[n]) for n in LEGS)
    return f"""
<body name="torso" childclass="robot">
  <freejoint name="root"/>
  <geom name="torso" type="box" size="0.09 0.055 0.035" pos="0 0 0.012" mass="{TORSO_MASS}"/>
  <body name="neck" pos="{_vec(NECK_POS)}">
    <joint name="neck_tilt" axis="0 -1 0" range="{_range(NECK_TILT_LIMIT_DEG)}" class="head"/>
    <geom name="neck" type="capsule" fromto="0 0 0 0 0 0.05" size="0.012" mass="0.03"/>
    <body name="head_pan_link" pos="{_vec(PAN_OFFSET)}">
      <joint name="head_pan" axis="0 0 1" range="{_range(HEAD_PAN_LIMIT_DEG)}" class="head"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="2e-6 2e-6 2e-6"/>
      <body name="head" pos="0 0 0">
        <joint name="head_tilt" axis="0 -1 0" range="{_range(HEAD_TILT_LIMIT_DEG)}" class="head"/>
        <geom name="head" type="box" size="0.04 0.035 0.03" pos="0.02 0 0" mass="{HEAD_MASS}"/>
        <camera name="head_camera" pos="{_vec(CAMERA_OFFSET)}" xyaxes="0 -1 0 0 0 1"
                fovy="{CAMERA_FOVY_DEG}"/>
      </body>
    </body>
  </body>
  {legs}
</body>"""


def robot_actuators() -> str:
    """A position servo per joint, named after its joint."""
    lines = [
        f'<position name="{leg}_{j}" joint="{leg}_{j}" class="leg"/>' for leg in LEGS for j in LEG_JOINTS
    ]
    lines += [f'<position name="{j}" joint="{j}" class="head"/>' for j in HEAD_JOINTS]
    return "\n".join(lines)


def robot_mjcf() -> str:
    """The robot as a standalone MJCF document: sim_field/robots/ers7.xml, which its profile names, is this
    text (``python -m sim_field.ers7`` rewrites it; tests/test_world.py checks that the two agree)."""
    return f"""<mujoco model="ers7">
<!-- Generated by `python -m sim_field.ers7` from sim_field/ers7.py: edit that, not this. -->
<compiler angle="radian" autolimits="true"/>
<default>{robot_defaults()}
</default>
<worldbody>{robot_body()}
</worldbody>
<actuator>
{robot_actuators()}
</actuator>
</mujoco>
"""


MJCF_PATH = Path(__file__).parent / "robots" / "ers7.xml"

if __name__ == "__main__":
    MJCF_PATH.write_text(robot_mjcf())
