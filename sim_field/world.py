"""Building and stepping a world: the field, one robot, MuJoCo physics, sensors and ground truth.

``build_world(...)`` is the one entry point. The World it returns is the physical side only: it takes joint
targets and gives back what the robot's sensors read (plus the ground truth, named as such). It knows nothing
of gaits, networks or evolution.

A robot is either built in (BUILTIN: a sim_field module that writes its MJCF, the biped) or a profile
(sim_field.profile: the ERS-7, any user's quadruped). Both give a World; a profile's is a ProfileWorld,
which also knows the profile and the legs' kinematics.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from sim_field import biped, native
from sim_field.compose import Composed, compose, compose_module, sensor
from sim_field.conditions import FieldPhysics
from sim_field.errors import ProfileError, WorldError
from sim_field.profile import LEGS, RobotProfile, load_profile, robot_names

BUILTIN = {"biped": biped}  # robots built from a sim_field module, looked up before the profiles
ACCEL_NOISE_M_S2 = 0.05  # standard deviation of accelerometer noise, m/s^2
GYRO_NOISE_RAD_S = 0.005  # standard deviation of gyro noise, rad/s
# one draw a reading: the accelerometer's three, then the gyro's three (the order two draws had)
IMU_NOISE_SD = np.array([ACCEL_NOISE_M_S2] * 3 + [GYRO_NOISE_RAD_S] * 3)


def known_robots(search: Sequence[str] = ()) -> tuple[str, ...]:
    """Every robot name build_world resolves: the built-in robots, then the profiles on the search path
    (at most 32 in all, what an Announce carries)."""
    return (*BUILTIN, *(name for name in robot_names(search) if name not in BUILTIN))[:32]


class Sensors(NamedTuple):
    """One reading of what the robot itself senses: joints (rad), IMU (m/s^2, rad/s), foot switches.
    Shapes are the robot's: (4, 3) legs, (3,) head, (4,) feet for a profile's quadruped; (2, 6), (0,), (2,)
    for the biped (sim_field.biped's LEGS x LEG_JOINTS, HEAD_JOINTS, FEET). (A named tuple: a closed-loop
    walk reads one every control step, and it is made in half a frozen dataclass's time.)"""

    time_s: float
    leg_joints_rad: np.ndarray  # (legs, joints): a quadruped's legs lf, rf, lh, rh, joints in profile order
    head_joints_rad: np.ndarray  # (3,): neck tilt, head pan, head tilt ((0,) for a robot without a head)
    accelerometer_m_s2: np.ndarray  # (3,) in the body frame, gravity included (reads +9.81 z standing)
    gyro_rad_s: np.ndarray  # (3,) in the body frame
    foot_contact: np.ndarray  # (feet,) bool


_STATE = native.STATE  # time, qpos, qvel, act, history, plugins
NON_FINITE = "non-finite state"  # why diverged() gives up on a simulation
UNSTABLE = "MuJoCo reported bad accelerations (simulation unstable)"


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


def _index(positions: np.ndarray) -> slice | np.ndarray:
    """Array positions as a slice where they are consecutive, else as they are."""
    p = np.asarray(positions, dtype=int)
    if p.size and np.array_equal(p, np.arange(p[0], p[0] + p.size)):
        return slice(int(p[0]), int(p[0]) + p.size)
    return p


def _actuator(model: mujoco.MjModel, joint: int) -> int | None:
    """The id of the first actuator that drives a joint, or None."""
    for a in range(model.nu):
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and model.actuator_trnid[a, 0] == joint:
            return a
    return None


class World:
    """A MuJoCo model and state of the field with one robot, with named access to its parts.

    Leg arrays are (legs, joints), the robot's own shape (``leg_shape``): (4, 3) for a profile's
    quadruped, (2, 6) for the biped. ``camera`` is the head camera's name (None without one).
    """

    camera: str | None = None

    def __init__(
        self,
        model: mujoco.MjModel,
        seed: int,
        name: str,
        leg_joints: Sequence[Sequence[str]],
        head_joints: Sequence[str],
        feet: Sequence[str],
        root_body: str,
        motor: bool = False,
        limits_rad: Mapping[str, tuple[float, float]] | None = None,
        sensor_prefix: str = "",
    ) -> None:
        """``leg_joints`` names each leg's joints (actuated hinges), ``feet`` the touch sensors
        ``<foot>_touch``; ``motor``: the legs are on torque motors; ``limits_rad`` overrides joint ranges;
        the sensors (accelerometer, gyro, touch, and ``<joint>_torque`` where there are) are named with
        ``sensor_prefix`` first."""
        self.model = model
        self.data = mujoco.MjData(model)
        self.rng = np.random.default_rng(seed)
        self.name = name
        self.motor = motor
        legs = [model.joint(j) for leg in leg_joints for j in leg]
        head = [model.joint(j) for j in head_joints]
        self.leg_shape = (len(leg_joints), len(legs) // len(leg_joints))
        self._leg_qpos = np.array([j.qposadr[0] for j in legs])
        self._leg_dof = np.array([j.dofadr[0] for j in legs])
        self._head_qpos = np.array([j.qposadr[0] for j in head], dtype=int)
        acts = {j.name: _actuator(model, j.id) for j in legs + head}
        if None in acts.values():
            missing = ", ".join(n for n, a in acts.items() if a is None)
            raise WorldError(f"robot {name!r}: joints without an actuator: {missing}")
        self._leg_act = np.array([acts[j.name] for j in legs], dtype=int)
        self._leg_gear = model.actuator_gear[self._leg_act, 0].copy()
        self._head_act = np.array([acts[j.name] for j in head], dtype=int)
        # the controls set every step, as slices where consecutive: a slice writes in a fraction of the time
        self._leg_ctrl, self._head_ctrl = _index(self._leg_act), _index(self._head_act)
        limits = {j.name: tuple(model.jnt_range[j.id]) for j in legs + head} | dict(limits_rad or {})
        self.leg_low, self.leg_high = (
            np.array([limits[j.name][k] for j in legs]).reshape(self.leg_shape) for k in (0, 1)
        )
        self.head_low, self.head_high = (np.array([limits[j.name][k] for j in head]) for k in (0, 1))
        self._accel = self._sensor_slice(f"{sensor_prefix}accelerometer")
        self._gyro = self._sensor_slice(f"{sensor_prefix}gyro")
        self._touch = np.array([self._sensor_slice(f"{sensor_prefix}{foot}_touch").start for foot in feet])
        torque = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"{sensor_prefix}{j.name}_torque")
            for j in legs
        ]
        # (legs x joints) positions in sensordata of the legs' actuator torques (N m), None without sensors
        self.leg_torque_adr = None if -1 in torque else model.sensor_adr[torque].copy()
        self.leg_torque_limit = _torque_limits(model, self._leg_act)
        self.leg_qpos, self.leg_dof = self._leg_qpos, self._leg_dof  # the leg joints in qpos and qvel
        # what sensors() reads, as slices where the positions are consecutive (as they are for the built-in
        # robots): a slice reads in a fraction of a fancy index's time
        imu = np.r_[self._accel, self._gyro]
        self._reads = tuple(_index(p) for p in (self._leg_qpos, self._head_qpos, imu, self._touch))
        self.root_body = model.body(root_body).id
        self._root_qpos = model.jnt_qposadr[model.body_jntadr[self.root_body]]
        self.conditions = FieldPhysics(model, self.root_body)  # the field's: nominal until applied
        self._bad_qacc = self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC]  # a view: reading it is cheap
        mujoco.mj_forward(model, self.data)  # positions are valid before the first step

    def _sensor_slice(self, name: str) -> slice:
        s = self.model.sensor(name)
        return slice(s.adr[0], s.adr[0] + s.dim[0])

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    def set_joint_targets(
        self, leg_targets_rad: np.ndarray | None, head_targets_rad: np.ndarray | None = None
    ) -> None:
        """Command position servos: leg targets (legs, joints) (None for legs on torque motors), head
        targets (3,)."""
        if leg_targets_rad is not None:
            self.data.ctrl[self._leg_ctrl] = np.asarray(leg_targets_rad).reshape(-1)
        if head_targets_rad is not None and len(head_targets_rad):
            self.data.ctrl[self._head_ctrl] = head_targets_rad

    def set_leg_torques(self, torques_nm: np.ndarray) -> None:
        """Command torque motors: joint torques (legs, joints), N m (the actuators' control ranges clip)."""
        self.data.ctrl[self._leg_ctrl] = np.asarray(torques_nm).reshape(-1) / self._leg_gear

    def leg_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Leg joint angles (legs, joints), rad, and speeds, rad/s, now (what a motor's encoder reads)."""
        shape = self.leg_shape
        return self.data.qpos[self._leg_qpos].reshape(shape), self.data.qvel[self._leg_dof].reshape(shape)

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
        q[self._leg_qpos] = np.asarray(leg_joints_rad).reshape(-1)
        q[self._head_qpos] = head_joints_rad
        r = self._root_qpos
        q[r : r + 3] = (x_m, y_m, z_m)
        q[r + 3 : r + 7] = (math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2))
        self.set_joint_targets(None if self.motor else leg_joints_rad, head_joints_rad)
        mujoco.mj_forward(self.model, self.data)

    def step(self, n: int = 1) -> None:
        """Advance the physics by n timesteps."""
        mujoco.mj_step(self.model, self.data, nstep=n)

    def restore(self, state: np.ndarray) -> None:
        """Return to a state a roll passed through (robot_agent.closed_loop's Record.states[k]), e.g.
        where a walk ended."""
        mujoco.mj_setState(self.model, self.data, state, _STATE)
        mujoco.mj_forward(self.model, self.data)

    @property
    def instability_warnings(self) -> int:
        """How often MuJoCo warned of bad accelerations since the robot was placed (the simulation is then
        unstable: diverged()); settable, as tests raise it where MuJoCo would warn."""
        return self._bad_qacc.number

    @instability_warnings.setter
    def instability_warnings(self, number: int) -> None:
        self._bad_qacc.number = number

    def diverged(self) -> str | None:
        """Why the simulation can no longer be trusted (non-finite state, MuJoCo instability), or None.
        (A sum is finite only if every term is, unless it overflows past 1e308: a state no sound
        simulation reaches. One sum costs a fraction of isfinite over the array.)"""
        if not math.isfinite(self.data.qpos.sum() + self.data.qvel.sum()):
            return NON_FINITE
        if self.instability_warnings > 0:
            return UNSTABLE
        return None

    def physics(self) -> native.Physics:
        """The world's physics for compiled code (sim_field.native; RuntimeError if it is not available)."""
        if not native.AVAILABLE:
            raise RuntimeError(f"MuJoCo's functions are not available to compiled code: {native.UNAVAILABLE}")
        m, d = self.model, self.data
        return native.Physics(
            native.MJ_STEP,
            native.MJ_GETSTATE,
            m._address,
            d._address,
            d.ctrl,
            d.qpos,
            d.qvel,
            d.sensordata,
            d.warning.number,
            self._leg_act,
            np.r_[self._accel, self._gyro],
            self._touch,
            int(self._root_qpos),
            mujoco.mj_stateSize(m, _STATE),
        )

    def sensors(self) -> Sensors:
        """What the robot senses now, with seeded IMU noise."""
        data, sd = self.data, self.data.sensordata
        noise = self.rng.standard_normal(6)  # scaled: = rng.normal(0, sd) draw for draw, 5x cheaper
        noise *= IMU_NOISE_SD
        legs, head, imu, touch = self._reads
        imu = sd[imu] + noise  # accelerometer, then gyro
        qpos = data.qpos
        return Sensors(
            time_s=float(data.time),
            leg_joints_rad=qpos[legs].reshape(self.leg_shape).copy(),  # copies of the live state
            head_joints_rad=qpos[head].copy(),
            accelerometer_m_s2=imu[:3],
            gyro_rad_s=imu[3:],
            foot_contact=sd[touch] > 0.0,
        )

    def head_joints_rad(self) -> np.ndarray:
        """The head's joint angles now (rad), as sensors() reads them: a copy of the live state."""
        return self.data.qpos[self._reads[1]].copy()

    def true_xy(self) -> tuple[float, float]:
        """The torso's ground-truth position (x, y) in field coordinates, m (true_pose's, cheaply)."""
        r = self._root_qpos
        return float(self.data.qpos[r]), float(self.data.qpos[r + 1])

    def true_pose(self) -> TruePose:
        """The torso's ground-truth pose in field coordinates."""
        r = self._root_qpos
        x, y, z = self.data.qpos[r : r + 3]
        w, qx, qy, qz = self.data.qpos[r + 3 : r + 7]
        yaw = math.atan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        up_z = 1 - 2 * (qx * qx + qy * qy)
        return TruePose(float(x), float(y), float(z), yaw, float(up_z))


def _torque_limits(model: mujoco.MjModel, actuators: np.ndarray) -> np.ndarray:
    """Each actuator's joint torque limit, N m (its forcerange, else its ctrlrange times its gear for a
    motor; inf without)."""
    limits = np.full(len(actuators), np.inf)
    for i, a in enumerate(actuators):
        if model.actuator_forcelimited[a]:
            limits[i] = np.abs(model.actuator_forcerange[a]).max()
        elif model.actuator_ctrllimited[a] and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE:
            limits[i] = np.abs(model.actuator_ctrlrange[a]).max() * abs(model.actuator_gear[a, 0])
    return limits


class ProfileWorld(World):
    """The world of a robot profile (a quadruped), checked against its model when built; it also gives
    the legs' kinematics and the camera's pose for the robot's own models (robot_agent). ``changes``: what
    it is simulated with that is not its model's own, in words; ``control_period_s`` its command period."""

    def __init__(self, composed: Composed, seed: int, profile: RobotProfile) -> None:
        model = composed.model
        self.profile, self.composed = profile, composed
        self.changes, self.control_period_s = composed.changes, composed.control_period_s
        self.camera = profile.camera
        leg_joints = [profile.legs[leg].joints for leg in LEGS]
        for joint in [model.joint(j) for leg in leg_joints for j in leg]:
            _check_joint(model, profile, joint, profile.actuator)
        for joint in [model.joint(j) for j in profile.head_joints]:
            _check_joint(model, profile, joint, "position")
        for leg in LEGS:
            _check_chain(model, profile, leg)
        super().__init__(
            model,
            seed,
            profile.name,
            leg_joints,
            profile.head_joints,
            LEGS,
            profile.imu_body,
            motor=profile.actuator == "motor",
            limits_rad=profile.limits_rad,
            sensor_prefix=sensor(""),
        )
        self._scratch: mujoco.MjData | None = None  # for camera_in_body

    def leg_frames(self) -> list[LegFrames]:
        """Each leg's kinematics at the reference pose (a scratch MjData: the world's state is untouched)."""
        m, d = self.model, mujoco.MjData(self.model)
        d.qpos[:] = m.qpos0
        r = self._root_qpos
        d.qpos[r : r + 7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
        mujoco.mj_kinematics(m, d)
        leg_qpos = self._leg_qpos.reshape(self.leg_shape)
        out = []
        for i, leg in enumerate(LEGS):
            spec_leg = self.profile.legs[leg]
            joints = [m.joint(j).id for j in spec_leg.joints]
            if spec_leg.foot_geom is not None:
                foot = d.geom(spec_leg.foot_geom).xpos.copy()
            else:
                foot = d.site(self.composed.foot_sites[i]).xpos.copy()
            out.append(
                LegFrames(
                    anchors=d.xanchor[joints].copy(),
                    axes=d.xaxis[joints].copy(),
                    foot=foot,
                    reference_rad=m.qpos0[leg_qpos[i]].copy(),
                    foot_radius_m=self.composed.foot_radius_m[i],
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


def _check_joint(model: mujoco.MjModel, profile: RobotProfile, joint, kind: str) -> None:
    """ProfileError unless the joint is a hinge with a range (here or in the profile) and a ``kind``
    actuator ("position" servo or torque "motor" with a torque limit)."""
    where = profile.where()
    if joint.type[0] != mujoco.mjtJoint.mjJNT_HINGE:
        raise ProfileError(f"{where}: joint {joint.name!r} is not a hinge")
    if joint.name not in profile.limits_rad and not model.jnt_limited[joint.id]:
        raise ProfileError(
            f"{where}: joint {joint.name!r} has no range in the model; give it one there or in [limits_deg]"
        )
    a = _actuator(model, joint.id)
    if a is None:
        raise ProfileError(f"{where}: joint {joint.name!r} has no actuator in {str(profile.mjcf)!r}")
    bias = model.actuator_biastype[a]
    is_position = bias == mujoco.mjtBias.mjBIAS_AFFINE and model.actuator_biasprm[a, 1] < 0
    is_motor = bias == mujoco.mjtBias.mjBIAS_NONE and model.actuator_gainprm[a, 0] == 1
    if not (is_position if kind == "position" else is_motor):
        raise ProfileError(
            f"{where}: the actuator of joint {joint.name!r} is not a {kind} actuator "
            f"(a <{'position' if kind == 'position' else 'motor'}> element)"
        )
    if kind == "motor" and not (model.actuator_ctrllimited[a] or model.actuator_forcelimited[a]):
        raise ProfileError(
            f"{where}: the motor of joint {joint.name!r} has no torque limit: give it a ctrlrange "
            "or forcerange (check that its default class applies: actuators take no childclass)"
        )


def _check_chain(m: mujoco.MjModel, profile: RobotProfile, leg: str) -> None:
    """ProfileError unless each joint of the leg is on the path from the previous one to the foot."""
    spec_leg = profile.legs[leg]
    foot = spec_leg.foot_geom or spec_leg.foot_site or spec_leg.foot_body
    if spec_leg.foot_geom:
        foot_body = m.geom(foot).bodyid[0]
    else:
        foot_body = m.site(foot).bodyid[0] if spec_leg.foot_site else m.body(foot).id
    chain = [m.jnt_bodyid[m.joint(j).id] for j in spec_leg.joints] + [foot_body]
    for parent, child in itertools.pairwise(chain):
        body = child
        while body not in (parent, 0):
            body = m.body_parentid[body]
        if body != parent:
            raise ProfileError(
                f"{profile.where()}: legs.{leg}: joints {', '.join(spec_leg.joints)} and foot {foot!r} must "
                f"follow each other from the body outwards, but {m.body(child).name!r} is not below "
                f"{m.body(parent).name!r}"
            )


def build_world(
    robot: str | RobotProfile = "ers7",
    field: bool = True,
    timestep: float | None = None,
    seed: int = 0,
    ball: bool = False,
    robot_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
    field_scale: float = 1.0,
) -> World:
    """Build a world: the RoboCup field (or a bare carpet when ``field`` is False) and one robot.

    ``robot`` is a built-in robot's name (BUILTIN: ``"biped"``), else a profile name or path
    (sim_field.profile) or a loaded profile, which gives a ProfileWorld; ``timestep`` is the physics step
    in s (None: the robot's: 0.004 s for the biped, a profile's [physics] or its model's own); ``seed``
    seeds the sensor noise; ``robot_pose`` is (x m, y m, yaw rad) of the torso at build time;
    ``field_scale`` makes a profile robot's field that many times the RoboCup field's size.
    """
    if timestep is not None and not 0.0005 <= timestep <= 0.005:
        raise WorldError(f"timestep must be in [0.0005, 0.005] s, got {timestep}")
    if isinstance(robot, str) and robot in BUILTIN:
        module = BUILTIN[robot]
        model = compose_module(module, timestep or 0.004, field, ball, robot_pose)
        leg_joints = [[f"{leg}_{j}" for j in module.LEG_JOINTS] for leg in module.LEGS]
        return World(model, seed, robot, leg_joints, module.HEAD_JOINTS, module.FEET, module.ROOT_BODY)
    profile = load_profile(robot, builtin=tuple(BUILTIN))
    if timestep is not None:
        profile = dataclasses.replace(profile, physics={**profile.physics, "timestep_s": timestep})
    return ProfileWorld(compose(profile, field, ball, robot_pose, field_scale), seed, profile)
