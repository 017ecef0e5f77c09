"""Evaluation: a candidate in, a Result or an ErrorReport out, with no network and no simulator in sight.

``evaluate(evaluator, candidate, agent_id)`` is the one path from a Candidate to its outcome, for the Zenoh
agent (robot_agent.agent), the base station's in-process pool (benchmarks) and tests alike. The work is an
``Evaluator``'s: the simulator's (robot_agent.simulation.SimEvaluator) or a user's, for example a driver for
a physical robot, plugged in with ``robot-agent run --evaluator MODULE:CALLABLE`` (``load_evaluator``). An
evaluator says which robots it walks, describes each (protocol.RobotSpec: gait spaces, fitnesses, trial
defaults), and walks a candidate, or refuses it with ``Refused(code, message)`` (PROTOCOL.md's error codes).
Whatever else it raises becomes a ``trial_failed`` report: a bad walk never takes the agent down.

This module imports neither zenoh nor mujoco, so an agent for a real robot needs neither the simulator.
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from types import ModuleType
from typing import Protocol, runtime_checkable

from protocol import Candidate, ErrorReport, ProtocolError, Result, RobotSpec

log = logging.getLogger("robot_agent")


@dataclass(frozen=True)
class TrialResult:
    """What a walk measured. Speeds in m/s along the course, durations in s."""

    speed_m_s: float  # the speed the robot measured itself (as TrialSettings.fitness says): the fitness
    true_speed_m_s: float  # the ground truth over the same interval, for validation
    fell: bool
    cut_reason: str | None  # None: the walk was not cut; else one of protocol.CUT_REASONS
    duration_s: float  # walking time, ramp-in included (simulated, or real on a robot)
    wall_s: float = 0.0  # wall-clock time the walk took
    detail: str = ""  # why it was cut, in words, where there is more to say
    peak_joint_speed_rad_s: float = 0.0  # the fastest any leg joint turned on the walk (after settling)
    torque_limit_fraction: float = 0.0  # of the walk's samples x leg joints, those at the torque limit

    def to_dict(self) -> dict:
        return asdict(self)


class Refused(Exception):
    """An evaluator cannot run a candidate: ``code`` is PROTOCOL.md's ErrorReport code (unknown_robot,
    unknown_gait_kind, bad_gait, unsafe_gait, trial_failed, ...), ``message`` says why, for a person."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(f"{code}: {message}")
        self.code, self.message = code, message


@runtime_checkable
class Evaluator(Protocol):
    """What serves trials: the robots it walks (their names, at most 32), the gait kinds their engines
    run, a robot's RobotSpec, one walk of a candidate, and close() when the agent stops.

    Threads: the agent walks one candidate at a time on its main thread, but answers base stations'
    questions about its robots (``robots``, ``describe``) on Zenoh's callback thread, also while a walk
    is under way, so those two must be safe to call then (and quick: a base station asks with a 1 s
    timeout, and asks again)."""

    def robots(self) -> tuple[str, ...]:
        """Every robot name it can walk (announced to base stations)."""
        ...

    def gait_kinds(self) -> tuple[str, ...]:
        """Every gait kind some robot of it walks (announced to base stations)."""
        ...

    def describe(self, robot: str) -> RobotSpec:
        """The robot's spec; Refused("unknown_robot", ...) for a robot it cannot walk."""
        ...

    def walk(self, candidate: Candidate) -> TrialResult:
        """Walk the candidate's trial and say what it measured; Refused for what it cannot run."""
        ...

    def close(self) -> None:
        """Release what it holds (a robot's connection, a renderer); called once, when the agent stops."""
        ...


def evaluate(evaluator: Evaluator, candidate: Candidate, agent_id: str) -> Result | ErrorReport:
    """The outcome of one candidate: a Result of its walk, or an ErrorReport saying why there is none.
    Never raises for anything the evaluator does; wall_s and cpu_s are the whole evaluation's (checks and
    walk; cpu_s the calling thread's CPU time: the trial's own, not the agent's network threads')."""
    started, cpu_started = time.monotonic(), time.thread_time()
    cid = candidate.candidate_id

    def report(code: str, message: str) -> ErrorReport:
        return ErrorReport(
            run_id=candidate.run_id,
            candidate_id=cid,
            agent_id=agent_id,
            code=code,
            message=message[:1000],
            lease=candidate.lease,
        )

    try:
        walk = evaluator.walk(candidate)
    except Refused as exc:
        log.warning("refusing %s: %s: %s", cid, exc.code, exc.message)
        return report(exc.code, exc.message)
    except Exception as exc:  # whatever the evaluator raises, the agent reports it and goes on
        log.exception("walking %s failed", cid)
        return report("trial_failed", f"{type(exc).__name__}: {exc}")
    try:
        return Result(
            run_id=candidate.run_id,
            candidate_id=cid,
            attempt=candidate.attempt,
            agent_id=agent_id,
            speed_m_s=walk.speed_m_s,
            true_speed_m_s=walk.true_speed_m_s,
            fell=walk.fell,
            cut_reason=walk.cut_reason,
            duration_s=walk.duration_s,
            wall_s=min(time.monotonic() - started, 3600.0),
            cpu_s=min(time.thread_time() - cpu_started, 3600.0),
            lease=candidate.lease,
        )
    except (ProtocolError, AttributeError) as exc:
        return report("trial_failed", f"the walk's outcome is not a valid Result: {exc}")


def load_evaluator(reference: str) -> Evaluator:
    """The evaluator a ``MODULE:CALLABLE`` reference names (MODULE a module name, or a .py file's path):
    CALLABLE() is called with no arguments and must return an Evaluator. ValueError saying what is wrong
    (bad reference, import error, wrong type)."""
    module_name, _, attribute = reference.rpartition(":")
    if not module_name or not attribute:
        raise ValueError(
            f"--evaluator must be MODULE:CALLABLE (a module name or a .py path), e.g. my_robot.driver:make, "
            f"got {reference!r}"
        )
    try:
        module = _import(module_name)
    except Exception as exc:  # the user's module, whatever it raises on import (a missing serial port, ...)
        detail = str(exc) if isinstance(exc, ImportError) else f"{type(exc).__name__}: {exc}"
        raise ValueError(f"cannot import evaluator module {module_name!r}: {detail}") from None
    factory: Callable[[], object] | None = getattr(module, attribute, None)
    if not callable(factory):
        raise ValueError(f"module {module_name!r} has no callable {attribute!r}")
    try:
        evaluator = factory()
    except Exception as exc:  # the user's code: say what it raised, do not crash with a traceback
        raise ValueError(f"{reference}() failed: {type(exc).__name__}: {exc}") from None
    if not isinstance(evaluator, Evaluator):
        raise ValueError(
            f"{reference}() returned a {type(evaluator).__name__}, not an Evaluator "
            "(robots, gait_kinds, describe and walk: robot_agent.evaluation.Evaluator)"
        )
    return evaluator


def _import(name: str) -> ModuleType:
    """A module by name, or from a .py file's path."""
    if not name.endswith(".py"):
        return importlib.import_module(name)
    path = Path(name)
    if not path.is_file():
        raise ImportError(f"no file {name}")
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
