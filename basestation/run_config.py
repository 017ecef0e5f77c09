"""A run's config.json: strategy, budget, gait kind and trial settings, validated when the run is created.

Keys (older runs lack the later ones; ``budget``, ``trial_settings``, ``hopeless_cut`` and ``run_space`` read
them with the values those runs had): ``strategy``, ``strategy_options`` (every option, defaults filled in),
``reevaluate`` (k survivors re-measured per generation, 0: off), ``seed``, ``generations`` and
``evaluations`` (the budget: either or both; null for no limit), ``gait_kind``, ``gait_space`` (the robot's
space of that kind, as GaitSpace.to_dict), ``robots_dir`` (the directory of the robot's profile, for local
agents; null for a robot they find by name), ``trial`` (TrialSettings fields but the seed, the robot's name
among them) and ``hopeless_cut`` (pass the strategy's must_beat() to agents), plus the session's network
settings. A robot of protocol.ROBOTS gives the default gait kind, course and time limit; a profile's are the
ERS-7's.
"""

from __future__ import annotations

from collections.abc import Mapping
from datetime import UTC, datetime
from typing import Any

from basestation.robots import RobotChoice, choose_robot
from basestation.strategies import make_strategy
from protocol import ROBOTS, GaitSpace, TrialSettings, gait_space

DEFAULT_TRIAL = {"robot": "ers7", "course_m": 1.0, "time_limit_s": 12.0, "ramp_s": 1.0}  # the ERS-7's (true)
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
    gait_kind: str | None = None,
    fitness: str | None = None,
    course_m: float | None = None,
    time_limit_s: float | None = None,
    hopeless_cut: bool = True,
    robot: RobotChoice | str = DEFAULT_TRIAL["robot"],
    **extra: Any,
) -> dict[str, Any]:
    """config.json of a new run: the strategy's full options, the budget, the robot and its gait space, the
    trial settings and extra. ``robot`` is a name or profile path (basestation.robots) or its choice; the
    gait kind, fitness, course and time limit default to the robot's (the fitness: its own vision if it can
    see; course and time limit from protocol.ROBOTS, the ERS-7's for a profile: 2 m with vision, 1 m true).

    ValueError (ProtocolError included) for an unknown strategy, gait kind, robot or fitness, a gait kind
    or fitness the robot cannot walk or measure, a bad option, a budget without any limit, or trial settings
    out of their bounds.
    """
    if gait_kind is not None:
        gait_space(gait_kind)  # names the known kinds if this one is unknown
    robot = robot if isinstance(robot, RobotChoice) else choose_robot(robot, gait_kind)
    space, info = robot.space, robot.info
    chosen = make_strategy(strategy, space, seed, reevaluate=reevaluate, **options)
    for name, value in (("generations", generations), ("evaluations", evaluations)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    if generations is None and evaluations is None:
        raise ValueError("a run needs a budget: a number of generations, of evaluations, or both")
    fitness = robot.fitnesses[0] if fitness is None else fitness
    if fitness not in CAMERA_HZ:
        raise ValueError(f"fitness must be one of {', '.join(CAMERA_HZ)}, got {fitness!r}")
    if fitness not in robot.fitnesses:
        measures = ", ".join(robot.fitnesses)
        raise ValueError(f"robot {robot.name!r} measures fitness {measures}, got {fitness!r}")
    defaults = info if info is not None else ROBOTS[DEFAULT_TRIAL["robot"]]  # a profile: the ERS-7's
    course, time_limit = defaults.course_for(fitness), defaults.time_limit_s
    trial = {
        **DEFAULT_TRIAL,
        "robot": robot.name,
        "course_m": course if course_m is None else course_m,
        "time_limit_s": time_limit if time_limit_s is None else time_limit_s,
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
        "gait_space": space.to_dict(),
        "robots_dir": robot.profile_dir,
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


def run_space(config: Mapping[str, Any]) -> GaitSpace:
    """The gait space a run searches (runs made before robot profiles searched protocol's)."""
    if config.get("gait_space") is not None:
        return GaitSpace.from_dict(config["gait_space"])
    return gait_space(config["gait_kind"])


def trial_settings(config: Mapping[str, Any], seed: int, must_beat_m_s: float | None) -> TrialSettings:
    """The TrialSettings of one candidate of the run."""
    return TrialSettings(**{**config["trial"], "must_beat_m_s": must_beat_m_s}, seed=seed)
