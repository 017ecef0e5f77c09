"""The real evolution loop in this process, for benchmarks that measure algorithms rather than distribution.

``evolve`` makes a run directory in a temporary directory (``basestation.run_config.new_config`` with the
robot's spec from ``robot_agent.simulation.describe``) and runs ``basestation.evolution.Evolution`` on it
with a ``PoolEvaluator`` around ``robot_agent.simulation.evaluate``: the same ask, trial seeds,
must_beat, truncation, fitness bands and tell as `basestation evolve`, and the same trial (safety check
included) as a Zenoh agent walks, without Zenoh or agents.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from basestation.evaluators import PoolEvaluator
from basestation.evolution import Evolution
from basestation.outcomes import Outcome
from basestation.run_config import new_config
from basestation.run_dir import RunDir
from protocol import DEFAULT_ROBOT
from robot_agent.simulation import describe, evaluate


def evolve(
    strategy: str,
    options: dict[str, Any],
    seed: int,
    *,
    robot: str = DEFAULT_ROBOT,
    workers: int = 1,
    **config: Any,
) -> tuple[list[Outcome], dict[str, Any]]:
    """One run's outcomes, in the order they were recorded (ask order with workers=1), and its summary.
    config: new_config's keyword arguments (budget, fitness, course_m, hopeless_cut, gait_kind, ...)."""
    with tempfile.TemporaryDirectory(prefix="evolve-") as tmp:
        settings = new_config("in-process", seed, strategy, options, robot=describe(robot), **config)
        run = RunDir.create(Path(tmp) / "run", settings)
        evolution = Evolution(run)
        summary = evolution.run(PoolEvaluator(evaluate, workers))
        return evolution.records, summary
