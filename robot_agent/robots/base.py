"""The one interface every robot offers the trial, the safety check, the evaluator and the base station.

A ``Robot`` says what it walks (gait kinds with their spaces, the default first, and the engine for each),
what it is made of as far as a walk engine and the safety check care (leg joint names and limits, head
joints, feet), how it is driven (control period, position servos or torque motors under the agent's PD
loop), whether it can see for itself (a camera on a pan-tilt head, what robot_agent.perception needs), how
its trial is laid out (``Layout``) and measured (its course: robot_agent.courses), and how its world is
built. ``spec`` is what the base station learns of it over the protocol (protocol.RobotSpec).

The two kinds of robot are robot_agent.robots.quadruped's (any robot profile: the ERS-7, bigdog, a user's)
and robots.biped's (seed 001's biped); robot_agent.robots resolves a name to one of them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from protocol import GaitSpace, ProtocolError, RobotSpec, TrialSettings, gait_space
from robot_agent.drive import Drive, SpeedTorque
from sim_field import World


@dataclass(frozen=True)
class Layout:
    """Where a trial puts the robot and what it forgives, in the robot's own size: the start pose (x m,
    y m, yaw rad in field coordinates) and its seeded placement error (sd, m and rad), the settling time
    before the walk (s), how far above the carpet the feet are put (m), the lane's half width beyond which
    a walk leaves its course (m), and the position sd beyond which a robot measuring by vision is lost
    (m)."""

    start: tuple[float, float, float]
    placement_noise_m: float = 0.01
    placement_noise_rad: float = 0.02
    settle_s: float = 0.3
    place_gap_m: float = 0.003
    half_width_m: float = 0.5
    lost_sd_m: float = 0.25


@dataclass(frozen=True)
class TrialDefaults:
    """A robot's trial defaults: course (m) measured by ground truth and by vision, time limit and ramp-in
    (s), and what its course is ("distance", or "fixed_time": the progress over the walk's fixed time)."""

    course: str = "distance"
    course_m: float = 1.0
    vision_course_m: float = 2.0
    time_limit_s: float = 12.0
    ramp_s: float = 1.0


@dataclass(frozen=True, eq=False)
class Robot(ABC):
    """One robot. Leg arrays are (legs, joints) in the robot's own shape; angles in rad."""

    name: str
    spaces: Mapping[str, GaitSpace]  # kind -> the robot's space of it, the default kind first
    joint_names: tuple[tuple[str, ...], ...]
    low: np.ndarray  # leg joint limits, rad
    high: np.ndarray
    head_joints: int  # 3 for a tilt-pan-tilt head, 0 for none
    feet: int
    control_period_s: float  # joint commands every this many s
    camera: bool  # it can see for itself: a head camera on a three-joint head
    layout: Layout
    defaults: TrialDefaults
    doc: str
    profile_file: Path | None = None  # the robot profile it was read from (None for a built-in robot)
    completed: str = "completed the course"  # what a walk that was not cut did, in words
    gains: tuple[float, float] | None = None  # PD gains of torque-motor legs (kp N m/rad, kd N m s/rad)
    speed_torque: SpeedTorque | None = None  # the torque motors' speed-torque limit (None: none)
    changes: tuple[str, ...] = ()  # what it is simulated with that is not its model's own, in words

    @property
    def default_kind(self) -> str:
        return next(iter(self.spaces))

    @property
    def fitnesses(self) -> tuple[str, ...]:
        """What the robot can measure its speed by, the default first: its own vision if it has a camera."""
        return ("vision", "true") if self.camera else ("true",)

    def gait_space(self, kind: str | None = None) -> GaitSpace:
        """The robot's space of a gait kind (default its first); ProtocolError for an unknown kind or one it
        does not walk."""
        if kind is None:
            return self.spaces[self.default_kind]
        if kind not in self.spaces:
            gait_space(kind)  # names the known kinds if this one is unknown
            walks = ", ".join(self.spaces)
            raise ProtocolError(f"robot {self.name!r} walks gait kinds {walks}, got {kind!r}")
        return self.spaces[kind]

    def engine(self, kind: str, params: Mapping[str, object]):
        """The walk engine (robot_agent.engines.WalkEngine) of a gait kind for this robot, from parameters
        its space validates; ProtocolError for a kind it does not walk or bad parameters."""
        self.gait_space(kind)
        return self._engine(kind, params)

    @abstractmethod
    def _engine(self, kind: str, params: Mapping[str, object]):
        """The engine of a kind this robot walks."""

    @abstractmethod
    def build_world(self, seed: int = 0) -> World:
        """A new world for this robot's trials: its arena and the robot at the layout's start."""

    def drive(self, world: World) -> Drive:
        """How the robot's joints follow targets in ``world``, one control period at a time."""
        substeps = max(1, round(self.control_period_s / world.model.opt.timestep))
        return Drive(world, substeps, self.gains, self.speed_torque)

    def settings(self, fitness: str | None = None, **overrides: object) -> TrialSettings:
        """This robot's TrialSettings for a fitness (default its first), with fields overridden
        (course_m, time_limit_s, seed, must_beat_m_s); ProtocolError for one it cannot measure."""
        return self.spec.trial_settings(fitness, **overrides)

    @cached_property
    def spec(self) -> RobotSpec:
        """What the base station learns of this robot (protocol.RobotSpec), made once."""
        d = self.defaults
        return RobotSpec(
            name=self.name,
            gait_spaces=tuple(self.spaces.values()),
            fitnesses=self.fitnesses,
            course=d.course,
            course_m=d.course_m,
            vision_course_m=d.vision_course_m,
            time_limit_s=d.time_limit_s,
            ramp_s=d.ramp_s,
            doc=self.doc,
            model_changes=self.changes,
        )
