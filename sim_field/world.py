"""Building and stepping a world: the field, one robot, MuJoCo physics, sensors and ground truth.

``build_world(...)`` is the one entry point. The World it returns is the physical side only: it takes joint
targets and gives back what the robot's sensors read (plus the ground truth, named as such). It knows nothing
of gaits, networks or evolution.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from sim_field.compose import compose
from sim_field.errors import ProfileError, WorldError
from sim_field.profile import LEGS, RobotProfile, load_profile

ACCEL_NOISE_M_S2 = 0.05  # standard deviation of accelerometer noise, m/s^2
GYRO_NOISE_RAD_S = 0.005  # standard deviation of gyro noise, rad/s


@dataclass(frozen=True)
class Sensors:
    """One reading of what the robot itself senses: joints (rad), IMU (m/s^2, rad/s), paw switches."""

    time_s: float
    leg_joints_rad: np.ndarray  # (4, 3): legs lf, rf, lh, rh; each leg's joints in its profile's order
    head_joints_rad: np.ndarray  # (3,): neck tilt, head pan, head tilt ((0,) for a robot without a head)
    accelerometer_m_s2: np.ndarray  # (3,) in the body frame, gravity included (reads +9.81 z standing)
    gyro_rad_s: np.ndarray  # (3,) in the body frame
    foot_contact: np.ndarray  # (4,) bool


@dataclass(frozen=True)
class TruePose:
    """Ground truth of the torso, for validation only: the robot cannot know this."""

    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float
    up_z: float  # z component of the torso's up axis: 1 upright, 0 on its side, -1 upside down


@dataclass(frozen=True)
class LegFrames:
    """One leg's kinematics at the model's reference pose (qpos0), in the root body's frame (m, rad): the
    three hinge axes (3, 3) through their anchors (3, 3), the foot point, and the reference joint angles.
    With these, FK is a product of rotations about the axes (robot_agent.kinematics)."""

    anchors: np.ndarray
    axes: np.ndarray
    foot: np.ndarray
    reference_rad: np.ndarray
    foot_radius_m: float


class World:
    """A MuJoCo model and state of the field with one robot, with named access to its parts.

    Leg arrays are (4, 3): legs in LEGS order (lf, rf, lh, rh), each leg's joints as its profile lists them.
    """

    def __init__(self, model: mujoco.MjModel, seed: int, profile: RobotProfile) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.rng = np.random.default_rng(seed)
        self.profile = profile
        leg_joints = [model.joint(j) for leg in LEGS for j in profile.legs[leg].joints]
        head_joints = [model.joint(j) for j in profile.head_joints]
        for joint in leg_joints + head_joints:
            if joint.type[0] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ProfileError(f"{profile.where()}: joint {joint.name!r} is not a hinge")
        self._leg_qpos = np.array([j.qposadr[0] for j in leg_joints])
        self._leg_dof = np.array([j.dofadr[0] for j in leg_joints])
        self._head_qpos = np.array([j.qposadr[0] for j in head_joints], dtype=int)
        self._leg_act, self._leg_gear = self._actuators(leg_joints, profile.actuator)
        self._head_act, _ = self._actuators(head_joints, "position")
        self.leg_low, self.leg_high = (a.reshape(4, 3) for a in self._limits(leg_joints))
        self.head_low, self.head_high = self._limits(head_joints)
        self._accel = self._sensor_slice("accelerometer")
        self._gyro = self._sensor_slice("gyro")
        self._touch = np.array([self._sensor_slice(f"{leg}_touch").start for leg in LEGS])
        self.root_body = model.body(profile.imu_body).id
        self._root_qpos = model.jnt_qposadr[model.body_jntadr[self.root_body]]
        for leg in LEGS:
            self._check_chain(leg, [model.joint(j).id for j in profile.legs[leg].joints])
        self.camera = profile.camera
        self._scratch: mujoco.MjData | None = None  # for camera_in_body
        mujoco.mj_forward(model, self.data)  # positions are valid before the first step

    def _actuators(self, joints, kind: str) -> tuple[np.ndarray, np.ndarray]:
        """Ids and gears of the actuator of each joint; ProfileError if one lacks it or it is not ``kind``."""
        m, where = self.model, self.profile.where()
        ids, gears = [], []
        for joint in joints:
            found = [
                a
                for a in range(m.nu)
                if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and m.actuator_trnid[a, 0] == joint.id
            ]
            if not found:
                raise ProfileError(
                    f"{where}: joint {joint.name!r} has no actuator in {str(self.profile.mjcf)!r}"
                )
            a = found[0]
            is_position = (
                m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE and m.actuator_biasprm[a, 1] < 0
            )
            is_motor = m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE and m.actuator_gainprm[a, 0] == 1
            if not (is_position if kind == "position" else is_motor):
                raise ProfileError(
                    f"{where}: the actuator of joint {joint.name!r} is not a {kind} actuator "
                    f"(a <{'position' if kind == 'position' else 'motor'}> element)"
                )
            if kind == "motor" and not (m.actuator_ctrllimited[a] or m.actuator_forcelimited[a]):
                raise ProfileError(
                    f"{where}: the motor of joint {joint.name!r} has no torque limit: give it a ctrlrange "
                    "or forcerange (check that its default class applies: actuators take no childclass)"
                )
            ids.append(a)
            gears.append(m.actuator_gear[a, 0])
        return np.array(ids, dtype=int), np.array(gears)

    def _limits(self, joints) -> tuple[np.ndarray, np.ndarray]:
        """Servo limits (rad) of the joints, (n,) each: the profile's, else the model's joint range."""
        limits = []
        for joint in joints:
            given = self.profile.limits_rad.get(joint.name)
            if given is None and not self.model.jnt_limited[joint.id]:
                raise ProfileError(
                    f"{self.profile.where()}: joint {joint.name!r} has no range in the model; "
                    "give it one there or in [limits_deg]"
                )
            limits.append(given or tuple(self.model.jnt_range[joint.id]))
        return np.array([lim[0] for lim in limits]), np.array([lim[1] for lim in limits])

    def _sensor_slice(self, name: str) -> slice:
        s = self.model.sensor(name)
        return slice(s.adr[0], s.adr[0] + s.dim[0])

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    def leg_frames(self) -> list[LegFrames]:
        """Each leg's kinematics at the reference pose (a scratch MjData: the world's state is untouched)."""
        m, d = self.model, mujoco.MjData(self.model)
        d.qpos[:] = m.qpos0
        r = self._root_qpos
        d.qpos[r : r + 7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
        mujoco.mj_kinematics(m, d)
        out = []
        for i, leg in enumerate(LEGS):
            spec_leg = self.profile.legs[leg]
            joints = [m.joint(j).id for j in spec_leg.joints]
            if spec_leg.foot_geom is not None:
                foot = d.geom(spec_leg.foot_geom).xpos.copy()
                radius = float(m.geom(spec_leg.foot_geom).size[0])
            else:
                foot = d.site(spec_leg.foot_site).xpos.copy()
                radius = 0.0
            out.append(
                LegFrames(
                    anchors=d.xanchor[joints].copy(),
                    axes=d.xaxis[joints].copy(),
                    foot=foot,
                    reference_rad=m.qpos0[self._leg_qpos[3 * i : 3 * i + 3]].copy(),
                    foot_radius_m=radius if spec_leg.foot_radius_m is None else spec_leg.foot_radius_m,
                )
            )
        return out

    def camera_in_body(self, head_joints_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The camera's position (3,), m, and axes (3, 3) (columns: x right, y up, z backwards) in the root
        body's frame with the head joints at these angles: the robot's own model of where it looks from
        (a scratch MjData; the world's state is untouched)."""
        if self._scratch is None:
            self._scratch = mujoco.MjData(self.model)
            r = self._root_qpos
            self._scratch.qpos[r : r + 7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
        d = self._scratch
        d.qpos[self._head_qpos] = head_joints_rad
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        mujoco.mj_camlight(self.model, d)  # cameras are placed after the bodies
        cam = self.model.camera(self.camera).id
        return d.cam_xpos[cam].copy(), d.cam_xmat[cam].reshape(3, 3).copy()

    def _check_chain(self, leg: str, joints: list[int]) -> None:
        """ProfileError unless each joint of the leg is on the path from the previous one to the foot."""
        m, spec_leg = self.model, self.profile.legs[leg]
        foot = spec_leg.foot_geom or spec_leg.foot_site
        foot_body = m.geom(foot).bodyid[0] if spec_leg.foot_geom else m.site(foot).bodyid[0]
        chain = [m.jnt_bodyid[j] for j in joints] + [foot_body]
        for parent, child in itertools.pairwise(chain):
            body = child
            while body not in (parent, 0):
                body = m.body_parentid[body]
            if body != parent:
                names = ", ".join(spec_leg.joints)
                raise ProfileError(
                    f"{self.profile.where()}: legs.{leg}: joints {names} and foot {foot!r} must follow each "
                    f"other from the body outwards, but {m.body(child).name!r} is not below "
                    f"{m.body(parent).name!r}"
                )

    def set_joint_targets(
        self, leg_targets_rad: np.ndarray | None, head_targets_rad: np.ndarray | None = None
    ) -> None:
        """Command position servos: leg targets (4, 3) (None for legs on torque motors), head targets (3,)."""
        if leg_targets_rad is not None:
            self.data.ctrl[self._leg_act] = np.asarray(leg_targets_rad).reshape(12)
        if head_targets_rad is not None and self._head_act.size:
            self.data.ctrl[self._head_act] = head_targets_rad

    def set_leg_torques(self, torques_nm: np.ndarray) -> None:
        """Command torque motors: joint torques (4, 3), N m (the actuators' control ranges clip them)."""
        self.data.ctrl[self._leg_act] = np.asarray(torques_nm).reshape(12) / self._leg_gear

    def leg_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Leg joint angles (4, 3), rad, and speeds (4, 3), rad/s, now (what a motor's encoder reads)."""
        return self.data.qpos[self._leg_qpos].reshape(4, 3), self.data.qvel[self._leg_dof].reshape(4, 3)

    def place(
        self,
        leg_joints_rad: np.ndarray,
        head_joints_rad: np.ndarray,
        x_m: float,
        y_m: float,
        z_m: float,
        yaw_rad: float,
    ) -> None:
        """Put the robot at rest in a pose (joints and torso); position servos are set to hold it there,
        torque motors are left at zero (their PD loop is the agent's)."""
        mujoco.mj_resetData(self.model, self.data)
        q = self.data.qpos
        q[self._leg_qpos] = np.asarray(leg_joints_rad).reshape(12)
        q[self._head_qpos] = head_joints_rad
        r = self._root_qpos
        q[r : r + 3] = (x_m, y_m, z_m)
        q[r + 3 : r + 7] = (math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2))
        motor = self.profile.actuator == "motor"
        self.set_joint_targets(None if motor else leg_joints_rad, head_joints_rad)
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
            leg_joints_rad=self.data.qpos[self._leg_qpos].reshape(4, 3).copy(),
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
    robot: str | RobotProfile = "ers7",
    field: bool = True,
    timestep: float = 0.004,
    seed: int = 0,
    ball: bool = False,
    robot_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> World:
    """Build a world: the RoboCup field (or a bare carpet when ``field`` is False) and one robot.

    ``robot`` is a profile name or path (sim_field.profile) or a loaded profile; ``timestep`` is the physics
    step in s (the ERS-7's servo model is stable up to 0.005 s); ``seed`` seeds the sensor noise;
    ``robot_pose`` is (x m, y m, yaw rad) of the torso at build time.
    """
    if not 0.0005 <= timestep <= 0.005:
        raise WorldError(f"timestep must be in [0.0005, 0.005] s, got {timestep}")
    profile = load_profile(robot)
    return World(compose(profile, timestep, field, ball, robot_pose), seed, profile)
