"""What the walk engines, the trial and the agent know of the robot they drive, read from its world.

``Robot.from_world(world)`` takes the legs' kinematics from the model (robot_agent.kinematics), the servo
limits, the standing pose (solved by IK from the profile's stance; a leg that cannot reach it is a
ProfileError), the robot's size and its gait spaces: protocol's spaces are the ERS-7's, and a robot
``scale`` times the ERS-7's leg length gets them scaled by GaitSpace.scaled, centred on its own stance,
with any bounds its profile gives. ``load_robot(name)`` builds (once per process) a world without the
field for engines made outside a trial.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from protocol import CPG, LOCUS, GaitSpace, ProtocolError
from robot_agent.kinematics import Leg
from sim_field import LEGS, ProfileError, ProfileWorld, RobotProfile, WorldError, build_world, ers7

REFERENCE_LEG_M = ers7.UPPER_LEG + 0.5 * (ers7.LOWER_LEG_FRONT + ers7.LOWER_LEG_REAR)  # protocol's spaces'
REACH_TOLERANCE_M = 1e-6  # the standing pose must be reached this closely
SPACES = {s.kind: s for s in (LOCUS, CPG)}  # the quadruped engines' kinds (robot_agent.engines)


@dataclass(frozen=True)
class Robot:
    """A robot's legs (LEGS order), limits (rad), standing pose, size and gait spaces."""

    profile: RobotProfile
    legs: tuple[Leg, ...]
    low: np.ndarray  # (4, 3) leg joint limits
    high: np.ndarray
    head_low: np.ndarray  # (3,) or (0,) without a head
    head_high: np.ndarray
    standing_rad: np.ndarray  # (4, 3)
    scale: float  # leg length over the ERS-7's
    spaces: dict[str, GaitSpace]
    sole_m: np.ndarray  # (4,) how far the sole is below each leg root's height, less the stance height

    @property
    def name(self) -> str:
        return self.profile.name

    @property
    def front(self) -> np.ndarray:
        return np.array([leg.front for leg in self.legs])

    @property
    def side(self) -> np.ndarray:
        return np.array([leg.side for leg in self.legs])

    @classmethod
    def from_world(cls, world: ProfileWorld) -> Robot:
        """The robot of a profile's world; ProfileError if a leg cannot reach its standing pose, WorldError
        for a built-in robot's world (the biped: robot_agent.robots.kit walks it)."""
        if not isinstance(world, ProfileWorld):
            raise WorldError(f"robot {world.name!r} is built in, not a profile: use robot_agent.robots.kit")
        profile = world.profile
        frames = world.leg_frames()
        legs = tuple(
            Leg(name, f, world.leg_low[i], world.leg_high[i])
            for i, (name, f) in enumerate(zip(LEGS, frames, strict=True))
        )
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
        return cls(
            profile=profile,
            legs=legs,
            low=world.leg_low,
            high=world.leg_high,
            head_low=world.head_low,
            head_high=world.head_high,
            standing_rad=standing,
            scale=scale,
            spaces=spaces,
            sole_m=np.array([f.foot_radius_m - leg.root[2] for f, leg in zip(frames, legs, strict=True)]),
        )

    def gait_space(self, kind: str) -> GaitSpace:
        """This robot's space of a gait kind; ProtocolError listing the known kinds."""
        try:
            return self.spaces[kind]
        except KeyError:
            raise ProtocolError(f"unknown gait kind {kind!r}; known: {', '.join(self.spaces)}") from None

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


def stance_feet(stance: dict[str, float], leg: Leg) -> np.ndarray:
    """Where a stance (front/rear x, outward y and height, m) puts a leg's foot, relative to its root."""
    end = "front" if leg.front else "rear"
    return np.array([stance[f"{end}_x_m"], leg.side * stance[f"{end}_y_m"], -stance[f"{end}_height_m"]])


def _mm(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{1000 * x:.1f}" for x in v) + ")"


@functools.cache
def load_robot(robot: str = "ers7") -> Robot:
    """The robot of a profile name or path, from a world without the field (cached per process)."""
    return Robot.from_world(build_world(robot, field=False))
