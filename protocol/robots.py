"""The robots a base station can ask for (TrialSettings.robot) and what each one walks: data both sides read.

A robot names its gait kinds (the first is the default one to evolve), the fitnesses it can measure (the
first is the default: its own vision where it has a camera, as in seed 000) and its
trial's default course and time limit. The agent side builds the robot's world and trial from the name
(robot_agent.robots: the built-in biped, or a robot profile such as the ERS-7's); the base station reads
this table for these robots' defaults without knowing how a robot is simulated (any other robot is a
profile whose gait space it asks ``robot-agent gait-space`` for, basestation.robots).
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol.errors import ProtocolError


@dataclass(frozen=True)
class Robot:
    """One robot: its gait kinds and fitnesses (each default first), and trial defaults (m, s).

    vision_course_m, if set, is the course when the robot measures its speed itself (fitness "vision"):
    its position estimates are good to a few cm, so a longer course keeps the speed's error small.
    """

    name: str
    gait_kinds: tuple[str, ...]
    fitnesses: tuple[str, ...]
    course_m: float
    time_limit_s: float
    doc: str
    vision_course_m: float | None = None

    def course_for(self, fitness: str) -> float:
        """The default course, m, for a fitness."""
        return self.vision_course_m if fitness == "vision" and self.vision_course_m else self.course_m

    @property
    def default_gait(self) -> str:
        return self.gait_kinds[0]


ROBOTS: dict[str, Robot] = {
    "ers7": Robot(
        "ers7",
        ("locus", "cpg"),
        ("vision", "true"),
        course_m=1.0,
        time_limit_s=12.0,
        doc="the ERS-7-like quadruped on the RoboCup field: speed over a course, by vision or ground truth",
        vision_course_m=2.0,  # benchmarks/vision_accuracy.py: median error 1.6% over 2 m
    ),
    "biped": Robot(
        "biped",
        ("biped",),
        ("true",),
        course_m=10.0,
        time_limit_s=31.0,
        doc="seed 001's child-sized biped on a flat floor: ground-truth speed over a fixed walk "
        "(time_limit_s less the ramp; course_m unused), no camera",
    ),
}


def robot(name: str) -> Robot:
    """The robot of that name, or ProtocolError listing the known robots."""
    try:
        return ROBOTS[name]
    except (KeyError, TypeError):
        raise ProtocolError(f"unknown robot {name!r}; known: {', '.join(ROBOTS)}") from None
