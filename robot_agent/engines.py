"""Walk engines: what turns a gait's parameters into joint targets, one control step at a time.

Every engine offers the trial the same small interface (``WalkEngine``), so a new engine (the CPG of seed
001, say) is one class and one line in ``ENGINES``. An engine is built for a robot (robot_agent.robot) from
parameters that the robot's gait space validates; bad parameters raise ProtocolError.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np

from protocol import ProtocolError, gait_space
from robot_agent.cpg.quadruped import CpgGait
from robot_agent.locus_gait import LocusGait
from robot_agent.robot import Robot
from sim_field import Sensors


class WalkEngine(Protocol):
    """What the trial needs of a walk engine. Angles in rad, lengths in m, times in s."""

    def standing_joints(self) -> np.ndarray:
        """Leg joint angles (4, 3) of the stance the robot is placed in before walking."""

    def stance_height_m(self) -> float:
        """Torso height above the carpet in that stance."""

    def nominal_speed_m_s(self) -> float:
        """The forward speed the engine means to walk at full amplitude: the walk's odometry."""

    def start(self, times_s: np.ndarray, amplitudes: np.ndarray) -> None:
        """Called once before walking with every control step's time and ramp-in amplitude (0..1)."""

    def targets(self, step: int, sensors: Sensors) -> np.ndarray:
        """Leg joint targets (4, 3) for control step ``step``, given what the robot senses now."""


ENGINES: dict[str, type] = {"locus": LocusGait, "cpg": CpgGait}


def make_engine(kind: str, params: Mapping[str, object], robot: Robot | None = None) -> WalkEngine:
    """The engine of a gait kind for a robot (default the ERS-7) built from its parameters; ProtocolError
    for an unknown kind or bad ones."""
    gait_space(kind)  # names the known kinds if this one is unknown
    if kind not in ENGINES:
        raise ProtocolError(f"no walk engine for gait kind {kind!r}; this agent runs {', '.join(ENGINES)}")
    return ENGINES[kind](params, robot)
