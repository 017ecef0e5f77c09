"""Walk engines: what turns a gait's parameters into joint targets, one control step at a time.

Every engine offers the trial the same small interface (``WalkEngine``), so a new engine is one class and
one line in its robot's table of engines (robot_agent.robots.quadruped.ENGINES for the quadruped's locus
and CPG engines; the biped's is its own, robot_agent.biped.gait). An engine is built for a robot
(``Robot.engine(kind, params)``) from parameters that the robot's gait space validates; bad parameters
raise ProtocolError. A quadruped's engines know their robot only as a ``LegRobot``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from protocol import GaitSpace
from robot_agent.kinematics import Leg
from sim_field import Sensors


class WalkEngine(Protocol):
    """What the trial needs of a walk engine. Angles in rad, lengths in m, times in s.

    An engine may also offer ``roll(first, physics, substeps, noise, record, imu)``: its control steps
    stepped with the physics in compiled code (robot_agent.closed_loop), which the trial then uses when
    nothing needs Python at every step (no hook, servos); a closed-loop engine reads its IMU through the
    trial's history ``imu`` (robot_agent.latency.delayed), as late as the trial's sensor latency."""

    def standing_joints(self) -> np.ndarray:
        """Leg joint angles (legs, joints) of the stance the robot is placed in before walking."""

    def stance_height_m(self) -> float:
        """Torso height above the carpet in that stance."""

    def nominal_speed_m_s(self) -> float:
        """The forward speed the engine means to walk at full amplitude: the walk's odometry."""

    def start(self, times_s: np.ndarray, amplitudes: np.ndarray) -> None:
        """Called before walking with every control step's time and ramp-in amplitude (0..1); called again
        with the same schedule, it starts the same walk over."""

    def targets(self, step: int, sensors: Sensors) -> np.ndarray:
        """Leg joint targets (legs, joints) for control step ``step``, given what the robot senses now
        (its IMU as late as the trial's sensor latency: robot_agent.latency)."""


class LegRobot(Protocol):
    """What a quadruped's walk engines need of their robot (robot_agent.robots.quadruped.Quadruped): its
    four legs' kinematics (LEGS order) and which are front and which side (+1 left), its size over the
    ERS-7's, its gait spaces, its leg IK from the standing pose and its stance height. Lengths in m."""

    legs: tuple[Leg, ...]
    scale: float

    @property
    def front(self) -> np.ndarray: ...

    @property
    def side(self) -> np.ndarray: ...

    def gait_space(self, kind: str | None = None) -> GaitSpace: ...

    def inverse(self, feet_m: np.ndarray) -> np.ndarray: ...

    def stance_height_m(self, front_height_m: float, rear_height_m: float) -> float: ...
