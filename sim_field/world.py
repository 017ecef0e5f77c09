"""Building and stepping a world: the field, one robot, MuJoCo physics, sensors and ground truth.

``build_world(...)`` is the one entry point. The World it returns is the physical side only: it takes joint
targets and gives back what the robot's sensors read (plus the ground truth, named as such). It knows nothing
of gaits, networks or evolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType

import mujoco
import numpy as np

from sim_field import biped, ers7
from sim_field import field as field_mjcf

MODELS = {"ers7": ers7, "biped": biped}  # robot name -> its MJCF module (see ers7.py and biped.py)
ROBOTS = tuple(MODELS)

# Contact: one softness for every contact, chosen once (time constant 10 ms, critically damped). It changes
# the speed of a gait by several cm/s (FACTS.md), so it is fixed here and covered by the calibration test.
CONTACT_SOLREF = (0.01, 1.0)
ACCEL_NOISE_M_S2 = 0.05  # standard deviation of accelerometer noise, m/s^2
GYRO_NOISE_RAD_S = 0.005  # standard deviation of gyro noise, rad/s


class WorldError(ValueError):
    """A world that cannot be built as asked (unknown robot, bad timestep...)."""


@dataclass(frozen=True)
class Sensors:
    """One reading of what the robot itself senses: joints (rad), IMU (m/s^2, rad/s), foot switches.
    Shapes are the robot's: (4, 3) legs, (3,) head, (4,) feet for the ERS-7; (2, 6), (0,), (2,) for the
    biped (its module's LEGS x LEG_JOINTS, HEAD_JOINTS, FEET)."""

    time_s: float
    leg_joints_rad: np.ndarray  # ERS-7 (4, 3): legs lf, rf, lh, rh; joints j1, j2, j3
    head_joints_rad: np.ndarray  # ERS-7 (3,): neck tilt, head pan, head tilt
    accelerometer_m_s2: np.ndarray  # (3,) in the body frame, gravity included (reads +9.81 z standing)
    gyro_rad_s: np.ndarray  # (3,) in the body frame
    foot_contact: np.ndarray  # ERS-7 (4,) bool


@dataclass(frozen=True)
class TruePose:
    """Ground truth of the torso, for validation only: the robot cannot know this."""

    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float
    up_z: float  # z component of the torso's up axis: 1 upright, 0 on its side, -1 upside down


def _mjcf(
    robot: ModuleType,
    robot_pos: tuple[float, float, float],
    robot_yaw: float,
    timestep: float,
    with_field: bool,
    ball: bool,
) -> str:
    world = (
        field_mjcf.field_body(ball=ball)
        if with_field
        else ('<geom name="carpet" type="plane" size="3 2 0.05" material="carpet" condim="3"/>')
    )
    return f"""
<mujoco model="gaitevo">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast"/>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.55 0.55 0.55" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
    <global offwidth="640" offheight="480"/>
    <map znear="0.01" zfar="40"/>
  </visual>
  <asset>{field_mjcf.field_assets()}</asset>
  <default>
    <geom solref="{CONTACT_SOLREF[0]} {CONTACT_SOLREF[1]}"/>
    {robot.robot_defaults()}
  </default>
  <worldbody>
    {world}
    {robot.robot_body(robot_pos, robot_yaw)}
  </worldbody>
  <actuator>{robot.robot_actuators()}</actuator>
  <sensor>{robot.robot_sensors()}</sensor>
</mujoco>"""


class World:
    """A MuJoCo model and state of the field with one robot, with named access to its parts."""

    def __init__(self, model: mujoco.MjModel, seed: int, robot: str = "ers7") -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.rng = np.random.default_rng(seed)
        self.robot = robot
        body = MODELS[robot]
        leg_joint_names = [f"{leg}_{j}" for leg in body.LEGS for j in body.LEG_JOINTS]
        self._leg_shape = (len(body.LEGS), len(body.LEG_JOINTS))
        self._leg_qpos = np.array([model.joint(n).qposadr[0] for n in leg_joint_names])
        self._head_qpos = np.array([model.joint(n).qposadr[0] for n in body.HEAD_JOINTS], dtype=int)
        self._leg_act = np.array([model.actuator(n).id for n in leg_joint_names])
        self._head_act = np.array([model.actuator(n).id for n in body.HEAD_JOINTS], dtype=int)
        self._accel = self._sensor_slice("accelerometer")
        self._gyro = self._sensor_slice("gyro")
        self._touch = np.array([self._sensor_slice(f"{foot}_touch").start for foot in body.FEET])
        self._root_qpos = model.joint("root").qposadr[0]
        mujoco.mj_forward(model, self.data)  # positions are valid before the first step

    def _sensor_slice(self, name: str) -> slice:
        s = self.model.sensor(name)
        return slice(s.adr[0], s.adr[0] + s.dim[0])

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    def set_joint_targets(
        self, leg_targets_rad: np.ndarray, head_targets_rad: np.ndarray | None = None
    ) -> None:
        """Command the servos: leg targets (legs, joints) in LEGS x LEG_JOINTS order, optional head ones."""
        self.data.ctrl[self._leg_act] = np.asarray(leg_targets_rad).reshape(-1)
        if head_targets_rad is not None:
            self.data.ctrl[self._head_act] = head_targets_rad

    def place(
        self,
        leg_joints_rad: np.ndarray,
        head_joints_rad: np.ndarray,
        x_m: float,
        y_m: float,
        z_m: float,
        yaw_rad: float,
    ) -> None:
        """Put the robot at rest in a pose (joints and torso) with its servos holding it there."""
        mujoco.mj_resetData(self.model, self.data)
        q = self.data.qpos
        q[self._leg_qpos] = np.asarray(leg_joints_rad).reshape(-1)
        q[self._head_qpos] = head_joints_rad
        r = self._root_qpos
        q[r : r + 3] = (x_m, y_m, z_m)
        q[r + 3 : r + 7] = (math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2))
        self.set_joint_targets(leg_joints_rad, head_joints_rad)
        mujoco.mj_forward(self.model, self.data)

    def step(self, n: int = 1) -> None:
        """Advance the physics by n timesteps."""
        mujoco.mj_step(self.model, self.data, nstep=n)

    def diverged(self) -> str | None:
        """Why the simulation can no longer be trusted (non-finite state, MuJoCo instability), or None."""
        if not np.all(np.isfinite(self.data.qpos)) or not np.all(np.isfinite(self.data.qvel)):
            return "non-finite state"
        if self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            return "MuJoCo reported bad accelerations (simulation unstable)"
        return None

    def sensors(self) -> Sensors:
        """What the robot senses now, with seeded IMU noise."""
        sd = self.data.sensordata
        return Sensors(
            time_s=self.time_s,
            leg_joints_rad=self.data.qpos[self._leg_qpos].reshape(self._leg_shape),
            head_joints_rad=self.data.qpos[self._head_qpos].copy(),
            accelerometer_m_s2=sd[self._accel] + self.rng.normal(0.0, ACCEL_NOISE_M_S2, 3),
            gyro_rad_s=sd[self._gyro] + self.rng.normal(0.0, GYRO_NOISE_RAD_S, 3),
            foot_contact=sd[self._touch] > 0.0,
        )

    def true_pose(self) -> TruePose:
        """The torso's ground-truth pose in field coordinates."""
        r = self._root_qpos
        x, y, z = self.data.qpos[r : r + 3]
        w, qx, qy, qz = self.data.qpos[r + 3 : r + 7]
        yaw = math.atan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        up_z = 1 - 2 * (qx * qx + qy * qy)
        return TruePose(float(x), float(y), float(z), yaw, float(up_z))


def build_world(
    robot: str = "ers7",
    field: bool = True,
    timestep: float = 0.004,
    seed: int = 0,
    ball: bool = False,
    robot_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> World:
    """Build a world: the RoboCup field (or a bare carpet when ``field`` is False) and one robot of ROBOTS
    (``"ers7"``, the quadruped, or ``"biped"``).

    ``timestep`` is the physics step in s (the servo model is stable up to 0.005 s); ``seed`` seeds the
    sensor noise; ``robot_pose`` is (x m, y m, yaw rad) of the torso at build time.
    """
    if robot not in ROBOTS:
        raise WorldError(f"unknown robot {robot!r}; known: {', '.join(ROBOTS)}")
    if not 0.0005 <= timestep <= 0.005:
        raise WorldError(f"timestep must be in [0.0005, 0.005] s, got {timestep}")
    x, y, yaw = robot_pose
    body = MODELS[robot]
    model = mujoco.MjModel.from_xml_string(
        _mjcf(body, (x, y, body.BUILD_HEIGHT_M), yaw, timestep, field, ball)
    )
    return World(model, seed, robot)
