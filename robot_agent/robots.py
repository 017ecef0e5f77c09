"""The robots the agent and the CLI can walk, by name, through one lookup: ``kit(name)``.

The biped is built in (sim_field.BUILTIN; robot_agent.biped's engine and trial) and is checked first; any
other name or path is a robot profile (sim_field.profile: the ERS-7, bigdog, a user's quadruped), walked
by robot_agent.robot's Robot with the quadruped engines and robot_agent.trial's Trial. A ``Kit`` holds what
the agent needs before it walks (gait spaces, engines, joint names and limits, for the safety check) and
how to make the robot's trial runner and its TrialConfig.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from protocol import BIPED, GaitSpace, ProtocolError, gait_space
from robot_agent.biped.gait import BipedGait
from robot_agent.biped.trial import BipedTrial, biped_config
from robot_agent.engines import ENGINES
from robot_agent.robot import load_robot
from robot_agent.trial import Trial, TrialConfig
from sim_field import biped, ers7, load_profile

GAIT_KINDS = (*ENGINES, BipedGait.kind)  # every gait kind some robot walks


@dataclass(frozen=True)
class Kit:
    """One robot: gait spaces (kind -> the robot's space, default first), engines, leg joint names and
    limits (legs, joints), rad, head joint count, feet, control period (s), camera (whether it can see
    for itself: a camera on a tilt-pan-tilt head, what robot_agent.trial's vision needs), trial and
    config makers, profile file."""

    name: str
    spaces: Mapping[str, GaitSpace]
    engines: Mapping[str, Callable[..., object]]  # kind -> (params) -> a walk engine for this robot
    joint_names: tuple[tuple[str, ...], ...]
    low: np.ndarray
    high: np.ndarray
    head_joints: int
    feet: int
    control_period_s: float
    camera: bool
    trial: Callable[[TrialConfig], object]  # config -> a runner with .config, .world, .run(params, ...)
    config: Callable[..., TrialConfig]  # keyword settings -> the runner's TrialConfig
    profile: Path | None = None  # the profile file (None for a built-in robot)
    completed: str = "completed the course"  # what a trial that was not cut did, in words

    @property
    def default_kind(self) -> str:
        return next(iter(self.spaces))

    @property
    def fitnesses(self) -> tuple[str, ...]:
        """What the robot can measure its speed by, the default first: its own vision if it has a camera."""
        return ("vision", "true") if self.camera else ("true",)

    def gait_space(self, kind: str) -> GaitSpace:
        """The robot's space of a gait kind; ProtocolError for an unknown kind or one it does not walk."""
        gait_space(kind)  # names the known kinds if this one is unknown
        if kind not in self.spaces:
            walks = ", ".join(self.spaces)
            raise ProtocolError(f"robot {self.name!r} walks gait kinds {walks}, got {kind!r}")
        return self.spaces[kind]

    def engine(self, kind: str, params: Mapping[str, object]):
        """The walk engine of a gait kind for this robot (ProtocolError as gait_space, or bad params)."""
        self.gait_space(kind)
        return self.engines[kind](params)


@functools.cache
def _biped_kit() -> Kit:
    limits = biped.joint_limits_rad()
    names = tuple(tuple(f"{leg}_{j}" for j in biped.LEG_JOINTS) for leg in biped.LEGS)
    low, high = (np.array([[limits[n][k] for n in leg] for leg in names]) for k in (0, 1))
    return Kit(
        name="biped",
        spaces={BIPED.kind: BIPED},
        engines={BipedGait.kind: BipedGait},
        joint_names=names,
        low=low,
        high=high,
        head_joints=len(biped.HEAD_JOINTS),
        feet=len(biped.FEET),
        control_period_s=biped.CONTROL_PERIOD_S,
        camera=False,
        trial=BipedTrial,
        config=biped_config,
        completed="walked the whole time",
    )


def _profile_kit(path: Path) -> Kit:
    robot = load_robot(str(path))
    profile = robot.profile
    return Kit(
        name=robot.name,
        spaces=robot.spaces,
        engines={kind: functools.partial(cls, robot=robot) for kind, cls in ENGINES.items()},
        joint_names=tuple(profile.legs[leg.name].joints for leg in robot.legs),
        low=robot.low,
        high=robot.high,
        head_joints=robot.head_low.size,
        feet=len(robot.legs),
        control_period_s=ers7.CONTROL_PERIOD_S,  # robot_agent.trial's, for every profile
        camera=profile.camera is not None and robot.head_low.size == 3,
        trial=functools.partial(Trial, robot=profile),
        config=TrialConfig,
        profile=profile.path,
    )


def kit(name: str, search: Sequence[Path | str] = ()) -> Kit:
    """The kit of a robot: the built-in biped, else a profile name or path (looked up in the built-in
    profiles, $GAITEVO_ROBOTS, then ``search``). WorldError (ProfileError) for a robot it cannot resolve or
    a profile that cannot be used."""
    if name in BUILTIN_KITS:
        return BUILTIN_KITS[name]()
    return _profile_kit(load_profile(name, search, builtin=tuple(BUILTIN_KITS)).path)


BUILTIN_KITS: dict[str, Callable[[], Kit]] = {"biped": _biped_kit}  # sim_field.BUILTIN's robots
