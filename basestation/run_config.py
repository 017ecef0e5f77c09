"""A run's config.json: strategy, budget, gait kind and trial settings, validated when the run is created.

Keys (older runs lack the later ones; ``budget``, ``trial_settings`` and ``hopeless_cut`` read them with the
values those runs had): ``strategy``, ``strategy_options`` (every option, defaults filled in), ``reevaluate``
(k survivors re-measured per generation, 0: off), ``seed``, ``generations`` and ``evaluations`` (the budget:
either or both; null for no limit), ``gait_kind``, ``trial`` (TrialSettings fields but the seed, the robot
among them) and ``hopeless_cut`` (pass the strategy's must_beat() to agents), plus the session's network
settings. The robot (protocol.ROBOTS) gives the default gait kind, course and time limit.
"""

from __future__ import annotations

from collections.abc import Mapping
from datetime import UTC, datetime
from typing import Any

from basestation.strategies import make_strategy
from protocol import TrialSettings, gait_space, robot

DEFAULT_TRIAL = {"robot": "ers7", "course_m": 1.0, "time_limit_s": 12.0, "ramp_s": 1.0}  # the ERS-7's
CAMERA_HZ = {"true": 0.0, "vision": 30.0}  # the head camera runs only when the fitness needs it


def new_config(
    run_id: str,
    seed: int,
    strategy: str,
    options: Mapping[str, Any],
    *,
    generations: int | None = 24,
    evaluations: int | None = None,
    reevaluate: int = 0,
    robot_name: str = "ers7",
    gait_kind: str | None = None,
    fitness: str = "true",
    course_m: float | None = None,
    time_limit_s: float | None = None,
    hopeless_cut: bool = True,
    **extra: Any,
) -> dict[str, Any]:
    """config.json of a new run: the strategy's full options, the budget, the trial settings and extra.
    The gait kind, course and time limit default to the robot's (protocol.ROBOTS).

    ValueError (ProtocolError included) for an unknown robot, strategy, gait kind or fitness, a gait kind
    or fitness the robot cannot walk or measure, a bad option, a budget without any limit, or trial settings
    out of their bounds.
    """
    chosen_robot = robot(robot_name)
    space = gait_space(gait_kind or chosen_robot.default_gait)
    if space.kind not in chosen_robot.gait_kinds:
        raise ValueError(
            f"robot {chosen_robot.name!r} walks gait kinds {', '.join(chosen_robot.gait_kinds)}, "
            f"got {space.kind!r}"
        )
    chosen = make_strategy(strategy, space, seed, reevaluate=reevaluate, **options)
    for name, value in (("generations", generations), ("evaluations", evaluations)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    if generations is None and evaluations is None:
        raise ValueError("a run needs a budget: a number of generations, of evaluations, or both")
    if fitness not in CAMERA_HZ:
        raise ValueError(f"fitness must be one of {', '.join(CAMERA_HZ)}, got {fitness!r}")
    if fitness not in chosen_robot.fitnesses:
        raise ValueError(
            f"robot {chosen_robot.name!r} measures fitness {', '.join(chosen_robot.fitnesses)}, "
            f"got {fitness!r}"
        )
    trial = {
        **DEFAULT_TRIAL,
        "robot": chosen_robot.name,
        "course_m": chosen_robot.course_for(fitness) if course_m is None else course_m,
        "time_limit_s": chosen_robot.time_limit_s if time_limit_s is None else time_limit_s,
        "camera_hz": CAMERA_HZ[fitness],
        "fitness": fitness,
        "must_beat_m_s": None,
    }
    TrialSettings(**trial)  # validate at the door
    return {
        "run_id": run_id,
        "strategy": strategy,
        "strategy_options": chosen.options,
        "reevaluate": reevaluate,
        "seed": seed,
        "generations": generations,
        "evaluations": evaluations,
        "gait_kind": space.kind,
        "trial": trial,
        "hopeless_cut": bool(hopeless_cut),
        "created_at": datetime.now(UTC).isoformat(timespec="seconds"),
        **extra,
    }


def budget(config: Mapping[str, Any]) -> tuple[int | None, int | None]:
    """(generations, evaluations) limits of a run; None where there is no such limit."""
    return config.get("generations"), config.get("evaluations")


def hopeless_cut(config: Mapping[str, Any]) -> bool:
    """Whether the run passes must_beat to agents (runs made before the option had no cut)."""
    return bool(config.get("hopeless_cut", False))


def trial_settings(config: Mapping[str, Any], seed: int, must_beat_m_s: float | None) -> TrialSettings:
    """The TrialSettings of one candidate of the run."""
    return TrialSettings(**{**config["trial"], "must_beat_m_s": must_beat_m_s}, seed=seed)
