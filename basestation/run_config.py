"""A run's config.json: strategy, budget, robot, gait kind and trial settings, validated at creation.

Keys (older runs lack the later ones; ``budget``, ``trial_settings``, ``hopeless_cut``, ``run_space`` and
``run_robot`` read them with the values those runs had): ``strategy``, ``strategy_options`` (every option,
defaults filled in), ``reevaluate`` (k survivors re-measured per generation, 0: off), ``seed``,
``generations`` and ``evaluations`` (the budget: either or both; null for no limit), ``robot`` (the robot's
RobotSpec map, as the agents described it), ``gait_kind``, ``gait_space`` (the robot's space of that kind,
as GaitSpace.to_dict), ``robots_dir`` (the directory of the robot's profile, for local agents; null for a
robot they find by name), ``trial`` (TrialSettings fields but the seed, the robot's name and the field's
``conditions`` among them: runs made before protocol version 7 have none and walked the nominal field) and
``hopeless_cut`` (pass the strategy's must_beat() to agents), ``replay_best`` and ``replay_trials`` (the
best gaits walked again at the end, and on how many fresh seeds: basestation.replay; runs made before had
none), ``from_run`` (the run whose best gait is the initial gait, `evolve --from`; null: none) and
``from_carried`` (the strategy options its strategy state gave the run, Strategy.carry_over), plus the
session's network settings. The gait kind, fitness, course and time limit default to the robot's
(RobotSpec).
"""

from __future__ import annotations

from collections.abc import Mapping
from datetime import UTC, datetime
from typing import Any

from basestation import replay
from basestation.strategies import check_strategy, make_strategy
from protocol import (
    FITNESS_KINDS,
    NOMINAL_FIELD,
    FieldConditions,
    GaitSpace,
    RobotSpec,
    TrialSettings,
    check_id,
    gait_space,
    space_from_map,
)

MAX_POPULATION = 10_000  # candidates per generation: the GA builds 10,000 in well under 1 s
MAX_AGENTS = 32  # local agent processes: each takes 130-216 MB of memory


def check_choices(
    strategy: str,
    options: Mapping[str, Any],
    *,
    reevaluate: int = 0,
    fitness: str | None = None,
    course_m: float | None = None,
    time_limit_s: float | None = None,
    generations: int | None = 24,
    evaluations: int | None = None,
    replay_best: int = replay.DEFAULT_BEST,
    replay_trials: int = replay.DEFAULT_TRIALS,
) -> None:
    """The checks of new_config that need no robot, so that a mistake is reported before agents are
    asked; ValueError (ProtocolError included) as new_config."""
    population = options.get("population")
    if isinstance(population, int) and not isinstance(population, bool) and population > MAX_POPULATION:
        raise ValueError(f"population must be at most {MAX_POPULATION:,}, got {population:,}")
    check_strategy(strategy, options, reevaluate)
    for name, value in (("generations", generations), ("evaluations", evaluations)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    if generations is None and evaluations is None:
        raise ValueError("a run needs a budget: a number of generations, of evaluations, or both")
    replay.check_plan(replay_best, replay_trials)
    if fitness is not None and fitness not in FITNESS_KINDS:
        raise ValueError(f"fitness must be one of {', '.join(sorted(FITNESS_KINDS))}, got {fitness!r}")
    given = {"course_m": course_m, "time_limit_s": time_limit_s}
    TrialSettings(ramp_s=0.0).replace(**{k: v for k, v in given.items() if v is not None})  # their bounds


def new_config(
    run_id: str,
    seed: int,
    strategy: str,
    options: Mapping[str, Any],
    *,
    robot: RobotSpec,
    robots_dir: str | None = None,
    generations: int | None = 24,
    evaluations: int | None = None,
    reevaluate: int = 0,
    gait_kind: str | None = None,
    fitness: str | None = None,
    course_m: float | None = None,
    time_limit_s: float | None = None,
    hopeless_cut: bool = True,
    replay_best: int = replay.DEFAULT_BEST,
    replay_trials: int = replay.DEFAULT_TRIALS,
    conditions: FieldConditions = NOMINAL_FIELD,
    **extra: Any,
) -> dict[str, Any]:
    """config.json of a new run: the strategy's full options, the budget, the robot's spec and the gait
    space searched, the trial settings (the field's conditions among them) and extra. The gait kind,
    fitness (its own vision if it can see), course and time limit default to the robot's; robots_dir is
    its profile's directory when given as a path.

    ValueError (ProtocolError included) for an unknown strategy or fitness, a gait kind or fitness the
    robot cannot walk or measure, a bad option, a budget without any limit, or trial settings out of their
    bounds.
    """
    check_choices(
        strategy,
        options,
        reevaluate=reevaluate,
        fitness=fitness,
        course_m=course_m,
        time_limit_s=time_limit_s,
        generations=generations,
        evaluations=evaluations,
        replay_best=replay_best,
        replay_trials=replay_trials,
    )
    space = robot.gait_space(gait_kind)
    chosen = make_strategy(strategy, space, seed, reevaluate=reevaluate, **options)
    trial = robot.trial_settings(
        fitness, course_m=course_m, time_limit_s=time_limit_s, conditions=conditions
    ).to_map()
    del trial["seed"]  # each candidate has its own
    return {
        "run_id": run_id,
        "strategy": strategy,
        "strategy_options": chosen.options,
        "reevaluate": reevaluate,
        "seed": seed,
        "generations": generations,
        "evaluations": evaluations,
        "robot": robot.to_map(),
        "gait_kind": space.kind,
        "gait_space": space.to_dict(),
        "robots_dir": robots_dir,
        "trial": trial,
        "hopeless_cut": bool(hopeless_cut),
        "replay_best": replay_best,
        "replay_trials": replay_trials,
        "created_at": datetime.now(UTC).isoformat(timespec="seconds"),
        **extra,
    }


_CONFIG_FIELDS: dict[str, tuple[tuple[type, ...], bool]] = {  # name: (JSON types, required)
    "run_id": ((str,), True),
    "strategy": ((str,), True),
    "strategy_options": ((dict,), True),
    "seed": ((int,), True),
    "gait_kind": ((str,), True),
    "trial": ((dict,), True),
    "generations": ((int, type(None)), False),
    "evaluations": ((int, type(None)), False),
    "reevaluate": ((int,), False),
    "robot": ((dict, type(None)), False),
    "gait_space": ((dict, type(None)), False),
    "robots_dir": ((str, type(None)), False),
    "hopeless_cut": ((bool,), False),
    "replay_best": ((int,), False),
    "replay_trials": ((int,), False),
    "from_run": ((str, type(None)), False),
    "from_carried": ((list, type(None)), False),
    "lease_s": ((int, float), False),
    "agents": ((int,), False),
    "agent_pace": ((int, float), False),
    "listen": ((list,), False),
    "zenoh_config": ((str, type(None)), False),
    "insecure": ((bool,), False),
}


def check_config(config: Mapping[str, Any], where: str = "config.json") -> None:
    """ValueError naming where, the field and the problem unless a run's config can be run from: each
    field of the right JSON type, a budget, the gait space, the trial settings and the robot valid."""
    for name, (kinds, required) in _CONFIG_FIELDS.items():
        if name not in config:
            if required:
                raise ValueError(f"{where} lacks {name!r}")
            continue
        value = config[name]
        if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
            allowed = " or ".join("null" if k is type(None) else k.__name__ for k in kinds)
            raise ValueError(f"{where} {name!r} must be {allowed}, got {value!r:.80}")
    try:
        check_id("run_id", config["run_id"])
        for name in ("generations", "evaluations"):
            if config.get(name) is not None and config[name] < 1:
                raise ValueError(f"{name} must be >= 1, got {config[name]}")
        if config["seed"] < 0:
            raise ValueError(f"seed must be >= 0, got {config['seed']}")
        replay.Plan.of(config)
        run_space(config)
        run_robot(config)
        trial_settings(config, 0, None)
    except (ValueError, TypeError, KeyError, AttributeError) as exc:  # ProtocolError included; bad shapes
        raise ValueError(f"{where}: {exc}") from None


def budget(config: Mapping[str, Any]) -> tuple[int | None, int | None]:
    """(generations, evaluations) limits of a run; None where there is no such limit."""
    return config.get("generations"), config.get("evaluations")


def hopeless_cut(config: Mapping[str, Any]) -> bool:
    """Whether the run passes must_beat to agents (runs made before the option had no cut)."""
    return bool(config.get("hopeless_cut", False))


def run_space(config: Mapping[str, Any]) -> GaitSpace:
    """The gait space a run searches (runs made before robot profiles searched protocol's)."""
    if config.get("gait_space") is not None:
        return space_from_map("config.json gait_space", config["gait_space"])
    return gait_space(config["gait_kind"])


def run_robot(config: Mapping[str, Any]) -> RobotSpec | None:
    """The spec of the run's robot (None for runs made before protocol version 4, which kept none)."""
    return RobotSpec.from_map(config["robot"], "config.json robot") if config.get("robot") else None


def trial_settings(config: Mapping[str, Any], seed: int, must_beat_m_s: float | None) -> TrialSettings:
    """The TrialSettings of one candidate of the run."""
    return TrialSettings(**{**config["trial"], "must_beat_m_s": must_beat_m_s}, seed=seed)


def run_conditions(config: Mapping[str, Any]) -> FieldConditions:
    """The field a run's trials walk on (runs made before protocol version 7: the nominal field)."""
    return trial_settings(config, 0, None).conditions
