"""The simulator as an Evaluator (robot_agent.evaluation): simulated robots walk candidates in MuJoCo.

``SimEvaluator.walk(candidate)`` resolves the candidate's robot (robot_agent.robots), checks the gait kind
and the parameters against the robot's space, builds the walk engine once, plans it over the trial's own
schedule for the safety check (robot_agent.safety) and walks that very engine in the robot's trial
(robot_agent.trial, one world per robot, made on first use and kept). Every refusal is a Refused with
PROTOCOL.md's code; what the simulation raises becomes trial_failed in ``evaluate``.

``evaluate(candidate)`` and ``describe(robot)`` do the same with one evaluator per process: top-level
functions, so a process pool (the base station's in-process evaluator, benchmarks) can call them.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from pathlib import Path

from protocol import Candidate, ErrorReport, ProtocolError, Result, RobotSpec
from robot_agent import evaluation
from robot_agent.evaluation import Refused, TrialResult
from robot_agent.robots import BUILTIN, Robot, known_robots, robot
from robot_agent.robots.quadruped import ENGINES
from robot_agent.safety import unsafe_targets
from robot_agent.trial import Trial
from sim_field import WorldError

LOCAL_AGENT_ID = "local"  # who an in-process evaluation says walked it


class SimEvaluator:
    """Walks every robot the registry resolves by name: the built-in ones and the profiles on the search
    path (built-in profiles, $GAITEVO_ROBOTS, then ``search``)."""

    def __init__(self, search: Sequence[Path | str] = ()) -> None:
        self.search = tuple(search)
        self._names = known_robots(self.search)
        self._trials: dict[str, Trial] = {}  # by robot name
        self._resolving = threading.Lock()  # describe() runs on the network's thread, beside walk()

    def robots(self) -> tuple[str, ...]:
        return self._names

    def gait_kinds(self) -> tuple[str, ...]:
        builtin = [kind for make in BUILTIN.values() for kind in make().spaces]
        return tuple(dict.fromkeys([*ENGINES, *builtin]))

    def robot(self, name: str) -> Robot:
        """The robot of a name this evaluator walks; Refused("unknown_robot") otherwise."""
        if name not in self._names:
            raise Refused("unknown_robot", f"this agent walks {', '.join(self._names)}, not {name!r}")
        try:
            with self._resolving:  # one build of a robot's model, whichever thread asks first
                return robot(name, self.search)
        except WorldError as exc:  # ProfileError included: a profile that cannot be used
            raise Refused("unknown_robot", str(exc)) from None

    def describe(self, name: str) -> RobotSpec:
        return self.robot(name).spec

    def trial(self, name: str) -> Trial:
        """The trial runner of a robot (its world made on first use, then kept)."""
        if name not in self._trials:
            self._trials[name] = Trial(self.robot(name))
        return self._trials[name]

    def close(self) -> None:
        """Release the trials' camera renderers."""
        for trial in self._trials.values():
            trial.close()

    def walk(self, candidate: Candidate) -> TrialResult:
        settings = candidate.trial
        trial = self.trial(settings.robot)
        walker = trial.robot
        if candidate.gait_kind not in walker.spaces:
            kinds = ", ".join(walker.spaces)
            raise Refused("unknown_gait_kind", f"this agent runs {kinds} on robot {walker.name!r}")
        try:
            engine = walker.engine(candidate.gait_kind, candidate.params)
        except ProtocolError as exc:
            raise Refused("bad_gait", str(exc)) from None
        try:
            unsafe = unsafe_targets(walker, engine, *trial.schedule(settings))
        except Exception as exc:  # an engine that cannot even plan the walk fails the trial, not the agent
            raise Refused("trial_failed", f"planning the walk: {type(exc).__name__}: {exc}") from None
        if unsafe is not None:
            raise Refused("unsafe_gait", unsafe)
        return trial.run(engine, settings)


_evaluator: SimEvaluator | None = None  # this process's, for evaluate() and describe()


def _local() -> SimEvaluator:
    global _evaluator
    if _evaluator is None:
        _evaluator = SimEvaluator()
    return _evaluator


def evaluate(candidate: Candidate) -> Result | ErrorReport:
    """One candidate's outcome, walked in this process (one SimEvaluator per process)."""
    return evaluation.evaluate(_local(), candidate, LOCAL_AGENT_ID)


def describe(robot_name: str, search: Sequence[Path | str] = ()) -> RobotSpec:
    """The RobotSpec of a robot name or profile path (Refused("unknown_robot") if none resolves)."""
    try:
        return robot(robot_name, search).spec
    except WorldError as exc:
        raise Refused("unknown_robot", str(exc)) from None
