"""The real evolution loop in this process, for benchmarks that measure algorithms rather than distribution.

``evolve`` makes a run directory in a temporary directory (``basestation.run_config.new_config`` with the
robot's spec from ``robot_agent.simulation.describe``) and runs ``basestation.evolution.Evolution`` on it
with a ``PoolEvaluator`` around ``robot_agent.simulation.evaluate``: the same ask, trial seeds,
must_beat, truncation, fitness bands and tell as `basestation evolve`, and the same trial (safety check
included) as a Zenoh agent walks, without Zenoh or agents. ``tell_true`` is a diagnostic that no run
can have: the strategy is told each trial's ground truth while the trial is walked as its fitness has it
(with vision: the head sweeping, the course the eyes measure), which tells the measurement's noise from
the trial's own dynamics.
"""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path
from typing import Any

from basestation.evaluators import PoolEvaluator
from basestation.evolution import Evolution
from basestation.outcomes import Outcome
from basestation.run_config import new_config
from basestation.run_dir import RunDir
from protocol import DEFAULT_ROBOT, Candidate, ErrorReport, Result
from robot_agent.simulation import describe, evaluate


def evolve(
    strategy: str,
    options: dict[str, Any],
    seed: int,
    *,
    robot: str = DEFAULT_ROBOT,
    workers: int = 1,
    tell_true: bool = False,
    **config: Any,
) -> tuple[list[Outcome], dict[str, Any]]:
    """One run's outcomes, in the order they were recorded (ask order with workers=1), and its summary.
    config: new_config's keyword arguments (budget, fitness, course_m, hopeless_cut, gait_kind, ...)."""
    with tempfile.TemporaryDirectory(prefix="evolve-") as tmp:
        settings = new_config("in-process", seed, strategy, options, robot=describe(robot), **config)
        run = RunDir.create(Path(tmp) / "run", settings)
        evolution = Evolution(run)
        summary = evolution.run(PoolEvaluator(evaluate_told_true if tell_true else evaluate, workers))
        return evolution.records, summary


def evaluate_told_true(candidate: Candidate) -> Result | ErrorReport:
    """``evaluate``, its Result's measured speed replaced by the same interval's ground truth."""
    outcome = evaluate(candidate)
    return (
        dataclasses.replace(outcome, speed_m_s=outcome.true_speed_m_s)
        if isinstance(outcome, Result)
        else outcome
    )
