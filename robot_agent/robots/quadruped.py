"""A robot profile's quadruped (the ERS-7, bigdog, a user's robot): what its walk engines, its trial and the
safety check know of it, read from its world.

``Quadruped.from_world(world)`` takes the legs' kinematics from the model (robot_agent.kinematics), the servo
limits, the standing pose (solved by IK from the profile's stance; a leg that cannot reach it is a
ProfileError), the robot's size and its gait spaces: protocol's spaces are the ERS-7's, and a robot
``scale`` times the ERS-7's leg length gets them scaled by GaitSpace.scaled, centred on its own stance,
with any bounds its profile gives. Its trial is the ERS-7's, scaled: a distance course on the RoboCup
field (1 m measured by ground truth, 2 m by vision), placement error, lane and lost threshold in
proportion to its size.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from protocol import CPG, LOCUS, ProtocolError
from robot_agent.cpg.quadruped import CpgGait
from robot_agent.drive import SpeedTorque
from robot_agent.gains import check_gains, default_gains
from robot_agent.kinematics import Leg
from robot_agent.locus_gait import LocusGait
from robot_agent.robots.base import Layout, Robot, TrialDefaults
from sim_field import LEGS, ProfileError, ProfileWorld, RobotProfile, World, WorldError, build_world, ers7

REFERENCE_LEG_M = ers7.UPPER_LEG + 0.5 * (ers7.LOWER_LEG_FRONT + ers7.LOWER_LEG_REAR)  # protocol's spaces'
REACH_TOLERANCE_M = 1e-6  # the standing pose must be reached this closely
SPACES = {s.kind: s for s in (LOCUS, CPG)}  # the quadruped engines' kinds (robot_agent.engines)
START = (-1.5, 0.0, 0.0)  # where the course starts on the field (x m, y m, yaw rad): 2 m ahead stay clear
DEFAULTS = TrialDefaults(course_m=1.0, vision_course_m=2.0, time_limit_s=12.0, ramp_s=1.0)
# vision_course_m: benchmarks/vision_accuracy.py measured a median error of 1.5% over 2 m
MAX_FIELD_SCALE = 3.0  # the course of a larger robot (over 3 ERS-7 legs, 0.45 m) stays 3 m, 9 m replayed
ENGINES: dict[str, type] = {"locus": LocusGait, "cpg": CpgGait}  # a quadruped's walk engines, by gait kind


@dataclass(frozen=True, eq=False, kw_only=True)
class Quadruped(Robot):
    """A profile's quadruped: legs (LEGS order), head limits (rad), standing pose, size."""

    robot_profile: RobotProfile
    legs: tuple[Leg, ...]
    head_low: np.ndarray  # (3,) or (0,) without a head
    head_high: np.ndarray
    standing_rad: np.ndarray  # (4, 3)
    scale: float  # leg length over the ERS-7's
    field_scale: float = 1.0  # its field (and course, start, time limit) over the RoboCup field's
    sole_m: np.ndarray  # (4,) how far the sole is below each leg root's height, less the stance height

    @property
    def front(self) -> np.ndarray:
        return np.array([leg.front for leg in self.legs])

    @property
    def side(self) -> np.ndarray:
        return np.array([leg.side for leg in self.legs])

    @classmethod
    def from_world(cls, world: ProfileWorld) -> Quadruped:
        """The robot of a profile's world; ProfileError if a leg cannot reach its standing pose, WorldError
        for a built-in robot's world (the biped: robot_agent.robots.robot resolves it)."""
        if not isinstance(world, ProfileWorld):
            raise WorldError(f"robot {world.name!r} is built in, not a profile: use robot_agent.robots.robot")
        profile = world.profile
        frames = world.leg_frames()
        legs = tuple(
            Leg(name, f, world.leg_low[i], world.leg_high[i])
            for i, (name, f) in enumerate(zip(LEGS, frames, strict=True))
        )
        _check_sides(profile, legs)
        standing = np.empty((4, 3))
        for i, leg in enumerate(legs):
            target = stance_feet(profile.standing, leg)
            standing[i], miss = leg.inverse(target)
            if miss > REACH_TOLERANCE_M:
                reached = leg.forward(standing[i])
                raise ProfileError(
                    f"{profile.where()}: leg {leg.name} cannot reach its standing pose: the foot at "
                    f"{_mm(target)} mm from the leg root is {1000 * miss:.1f} mm away from the nearest "
                    f"point within its joint limits, {_mm(reached)} mm (joints "
                    f"{np.degrees(standing[i]).round(1).tolist()} degrees, limits "
                    f"{np.degrees(leg.low).round(1).tolist()}..{np.degrees(leg.high).round(1).tolist()})"
                )
        scale = profile.gait_scale or float(np.mean([leg.length_m for leg in legs])) / REFERENCE_LEG_M
        unknown = sorted(set(profile.gait_bounds) - set(SPACES))
        if unknown:
            raise ProfileError(f"{profile.where()}: unknown gait kind gait.{unknown[0]}")
        try:
            spaces = {
                kind: space.scaled(scale, profile.standing, profile.gait_bounds.get(kind))
                for kind, space in SPACES.items()
            }
        except ProtocolError as exc:
            raise ProfileError(f"{profile.where()}: {exc}") from None
        heads = world.head_low.size
        gains, speed_torque = _motors(world, profile, standing)
        size = min(scale, MAX_FIELD_SCALE)  # the field, course and lane follow the robot's size
        field_scale = 1.0 if profile.camera is not None else max(1.0, size)  # vision knows one field
        return cls(
            name=profile.name,
            spaces=spaces,
            joint_names=tuple(profile.legs[leg].joints for leg in LEGS),
            low=world.leg_low,
            high=world.leg_high,
            head_joints=heads,
            feet=len(LEGS),
            control_period_s=world.control_period_s,
            camera=profile.camera is not None and heads == 3,
            layout=Layout(
                start=(START[0] * field_scale, START[1], START[2]),
                placement_noise_m=0.01 * scale,
                place_gap_m=0.003 * scale,
                half_width_m=0.5 * scale,
                lost_sd_m=0.25 * scale,
            ),
            defaults=scaled_defaults(field_scale),
            doc=f"{profile.name}: a quadruped (robot profile {profile.path.name}) on the RoboCup field; its "
            "speed over a course, measured by its own vision or by ground truth",
            profile_file=profile.path,
            gains=gains,
            speed_torque=speed_torque,
            changes=world.changes + _motor_changes(profile, gains),
            field_scale=field_scale,
            robot_profile=profile,
            legs=legs,
            head_low=world.head_low,
            head_high=world.head_high,
            standing_rad=standing,
            scale=scale,
            sole_m=np.array([f.foot_radius_m - leg.root[2] for f, leg in zip(frames, legs, strict=True)]),
        )

    def _engine(self, kind: str, params: Mapping[str, object]):
        return ENGINES[kind](params, self)

    def build_world(self, seed: int = 0) -> World:
        """The RoboCup field with the robot at its course's start."""
        return build_world(
            self.robot_profile, robot_pose=self.layout.start, seed=seed, field_scale=self.field_scale
        )

    def inverse(self, feet_m: np.ndarray) -> np.ndarray:
        """Joint targets (n, 4, 3), rad, within the limits, for foot targets (n, 4, 3) relative to the leg
        roots: from the standing pose, on its branch; a target out of reach ends at the nearest point."""
        joints = np.empty_like(feet_m)
        for i, leg in enumerate(self.legs):
            joints[:, i], _ = leg.inverse(feet_m[:, i], self.standing_rad[i])
        return joints

    def stance_height_m(self, front_height_m: float, rear_height_m: float) -> float:
        """Height of the root body's origin above the carpet when the feet stand that far below the leg
        roots (front and rear), m."""
        return 0.5 * (front_height_m + rear_height_m) + float(np.mean(self.sole_m))


def scaled_defaults(field_scale: float) -> TrialDefaults:
    """The trial defaults on a field ``field_scale`` times the RoboCup field's: the courses that much
    longer, the time limit by its square root (a dynamically similar gait's speed grows so), the ramp
    kept. Scale 1 gives DEFAULTS exactly."""
    if field_scale == 1.0:
        return DEFAULTS
    return TrialDefaults(
        course_m=DEFAULTS.course_m * field_scale,
        vision_course_m=DEFAULTS.vision_course_m * field_scale,
        time_limit_s=DEFAULTS.time_limit_s * field_scale**0.5,
        ramp_s=DEFAULTS.ramp_s,
    )


def _check_sides(profile: RobotProfile, legs: tuple[Leg, ...]) -> None:
    """ProfileError unless each leg's hip lies on its side (left: +y, right: -y) and the fore legs' hips
    ahead of the hind legs' (+x), in the root body's frame."""
    where = profile.where()
    for leg in legs:
        y = leg.root[1] if abs(leg.root[1]) > 1e-4 else leg.frames.foot[1]
        if np.sign(y) != leg.side:
            side, other = ("left", "right") if leg.side > 0 else ("right", "left")
            raise ProfileError(
                f"{where}: legs.{leg.name} is a {side} leg, but its hip (joint "
                f"{profile.legs[leg.name].joints[0]!r}) lies on the {other} of the body (y = {y:+.3f} m; +y "
                "is left): lf, lh are left fore and hind, rf, rh right (a maker's RL is rear left: lh)"
            )
    fore = np.mean([leg.root[0] for leg in legs if leg.front])
    hind = np.mean([leg.root[0] for leg in legs if not leg.front])
    if fore <= hind:
        raise ProfileError(
            f"{where}: the fore legs' hips (lf, rf: x = {fore:+.3f} m) are not ahead of the hind "
            f"legs' (lh, rh: x = {hind:+.3f} m; +x is forward): swap the fore and hind legs' tables"
        )


def _motors(
    world: ProfileWorld, profile: RobotProfile, standing: np.ndarray
) -> tuple[tuple[float, float] | None, SpeedTorque | None]:
    """The PD gains (the profile's, checked, else derived) and the speed-torque limit of torque motors;
    (None, None) for position servos."""
    if profile.actuator != "motor":
        return None, None
    motor = profile.motor
    peak = world.leg_torque_limit if motor.peak_torque_nm is None else np.tile(motor.peak_torque_nm, 4)
    if motor.kp is None:
        gains = default_gains(world, standing, peak)
    else:
        check_gains(world, standing, motor.kp, motor.kd)
        gains = (motor.kp, motor.kd)
    if motor.no_load_speed_rad_s is None:
        return gains, None
    return gains, SpeedTorque(np.tile(motor.no_load_speed_rad_s, 4), np.asarray(peak, dtype=float))


def _motor_changes(profile: RobotProfile, gains: tuple[float, float] | None) -> tuple[str, ...]:
    """The derived PD gains in words, if they were derived."""
    if gains is None or profile.motor.kp is not None:
        return ()
    return (
        f"PD gains kp {gains[0]:.3g} N m/rad, kd {gains[1]:.3g} N m s/rad (derived: the profile gives none)",
    )


def stance_feet(stance: dict[str, float], leg: Leg) -> np.ndarray:
    """Where a stance (front/rear x, outward y and height, m) puts a leg's foot, relative to its root."""
    end = "front" if leg.front else "rear"
    return np.array([stance[f"{end}_x_m"], leg.side * stance[f"{end}_y_m"], -stance[f"{end}_height_m"]])


def _mm(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{1000 * x:.1f}" for x in v) + ")"


def load_quadruped(profile: RobotProfile) -> Quadruped:
    """The quadruped of a loaded profile, from a world without the field."""
    return Quadruped.from_world(build_world(profile, field=False))
