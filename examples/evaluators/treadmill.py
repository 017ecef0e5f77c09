"""An example evaluator: how a robot that is not simulated plugs into gaitevo's agents.

``robot-agent run --evaluator examples/evaluators/treadmill.py:make`` serves a base station's trials with
this module instead of the MuJoCo simulator; a driver for a physical robot has the same shape. An
evaluator (robot_agent.evaluation.Evaluator) names the robots it walks, describes each one
(protocol.RobotSpec: the gait spaces the base station searches, what the robot measures its speed by, its
trial defaults) and walks one candidate at a time, returning a TrialResult, or raising Refused with
PROTOCOL.md's error code for what it cannot run. The agent does the rest: announcing, leases, submission,
retries, back-off.

A real driver would, in ``walk``, send the gait's parameters to the robot, start it at the course's start,
time it over ``candidate.trial.course_m`` with its own sensors and return what it measured. So that this
example runs anywhere (no robot, no MuJoCo), the "robot" here is a treadmill formula: the ERS-7's locus
gait space, walked at the stride over the stance time, less a penalty for leaving the gait the robot is
comfortable with, plus measurement noise from the trial's seed. Its best speed is known (about 0.86 m/s;
the default gait walks 0.21 m/s), which makes it a handy check of a search strategy too.
"""

from __future__ import annotations

import math

import numpy as np

from protocol import LOCUS, Candidate, ProtocolError, RobotSpec
from robot_agent.evaluation import Refused, TrialResult

NAME = "treadmill"
COMFORT = {"period_s": 0.35, "duty_factor": 0.5, "front_height_m": 0.09, "rear_height_m": 0.10}
NOISE_SD = 0.01  # m/s, the measurement's noise

SPEC = RobotSpec(
    name=NAME,
    gait_spaces=(LOCUS,),
    fitnesses=("true",),
    course="distance",
    course_m=1.0,
    vision_course_m=1.0,
    time_limit_s=12.0,
    ramp_s=1.0,
    doc="an example evaluator (examples/evaluators/treadmill.py): a formula for the speed of a locus gait",
)


class Treadmill:
    """The example's robot: one robot, one gait kind, a speed formula."""

    def robots(self) -> tuple[str, ...]:
        return (NAME,)

    def gait_kinds(self) -> tuple[str, ...]:
        return (LOCUS.kind,)

    def describe(self, robot: str) -> RobotSpec:
        if robot != NAME:
            raise Refused("unknown_robot", f"this evaluator walks {NAME!r}, not {robot!r}")
        return SPEC

    def walk(self, candidate: Candidate) -> TrialResult:
        settings = candidate.trial
        self.describe(settings.robot)
        if candidate.gait_kind != LOCUS.kind:
            raise Refused("unknown_gait_kind", f"{NAME} walks the locus gait, not {candidate.gait_kind!r}")
        try:
            p = LOCUS.validate(candidate.params)
        except ProtocolError as exc:
            raise Refused("bad_gait", str(exc)) from None
        true_speed = speed_m_s(p)
        measured = true_speed + np.random.default_rng(settings.seed).normal(0.0, NOISE_SD)
        walk_s = settings.course_m / true_speed if true_speed > 0 else math.inf
        if walk_s > settings.time_limit_s - settings.ramp_s:  # too slow for the course: cut by time
            return TrialResult(measured, true_speed, False, "time", settings.time_limit_s)
        return TrialResult(measured, true_speed, False, None, settings.ramp_s + walk_s)

    def close(self) -> None:
        """Nothing to release; a driver would close its connection to the robot here."""


def speed_m_s(p: dict[str, float]) -> float:
    """The treadmill's speed of a locus gait, m/s: stride over stance time, scaled down the further the gait
    is from the robot's comfortable one."""
    nominal = p["stride_m"] / (p["duty_factor"] * p["period_s"])
    strain = sum(
        ((p[k] - v) / (LOCUS.parameter(k).high - LOCUS.parameter(k).low)) ** 2 for k, v in COMFORT.items()
    )
    return float(nominal * math.exp(-8.0 * strain))


def make() -> Treadmill:
    """The evaluator `robot-agent run --evaluator examples/evaluators/treadmill.py:make` loads."""
    return Treadmill()
