"""Walk engines: what turns a gait's parameters into joint targets, one control step at a time.

Every engine offers the trial the same small interface (``WalkEngine``), so a new engine is one class and
one line in ``ENGINES`` (the quadruped's engines; the biped's is its own, robot_agent.biped.gait). An engine
is built for a robot (robot_agent.robots: ``Robot.engine(kind, params)``) from parameters that the robot's
gait space validates; bad parameters raise ProtocolError.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from robot_agent.cpg.quadruped import CpgGait
from robot_agent.locus_gait import LocusGait
from sim_field import Sensors


class WalkEngine(Protocol):
    """What the trial needs of a walk engine. Angles in rad, lengths in m, times in s."""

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
        """Leg joint targets (legs, joints) for control step ``step``, given what the robot senses now."""


ENGINES: dict[str, type] = {"locus": LocusGait, "cpg": CpgGait}  # the quadruped's, by gait kind
