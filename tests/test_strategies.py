"""Every strategy behind the ask/tell interface: bounds, determinism, checkpoints, options, silence."""

import json

import numpy as np
import pytest

from basestation.strategies import (
    OPTION_DOCS,
    STRATEGIES,
    SUMMARIES,
    Reevaluated,
    make_strategy,
    parse_options,
    strategy_from_state,
)
from protocol import LOCUS, GaitSpace, Parameter

NAMES = list(STRATEGIES)


def speed(vector: np.ndarray) -> float:
    """A smooth stand-in fitness, best at 80 % of every range, with a little structure."""
    unit = (vector - LOCUS.lows) / (LOCUS.highs - LOCUS.lows)
    return float(0.5 - np.sum((unit - 0.8) ** 2) + 0.01 * np.sin(7 * unit).sum())


def run(strategy, generations: int, shuffle: bool = False) -> list[list[np.ndarray]]:
    asked = []
    for g in range(generations):
        xs = strategy.ask()
        asked.append(xs)
        told = xs[::-1] if shuffle and g % 2 else xs
        strategy.tell(told, [speed(x) for x in told])
    return asked


def same(a: list[list[np.ndarray]], b: list[list[np.ndarray]]) -> bool:
    return len(a) == len(b) and all(
        len(x) == len(y) and all(np.array_equal(p, q) for p, q in zip(x, y, strict=True))
        for x, y in zip(a, b, strict=True)
    )


STEP_FACTORS = {"period_s": 2.0, "stride_m": 0.25}  # per-parameter steps of the CMA-ES family (stds)
SEARCHED = ["stride_m", "period_s", "front_height_m"]  # the parameters cmaes moves (search)


def variants():
    return [(name, {}) for name in NAMES] + [
        ("ga", {"reevaluate": 2}),
        ("cmaes", {"stds": STEP_FACTORS}),
        ("cmaes", {"search": SEARCHED}),
    ]


@pytest.mark.parametrize(("name", "extra"), variants())
def test_candidates_are_in_bounds_and_the_first_is_the_initial_gait(name, extra):
    strategy = make_strategy(name, LOCUS, 4, **extra)
    first = strategy.ask()
    assert np.array_equal(first[0], LOCUS.to_vector(LOCUS.defaults))
    assert same([strategy.ask()], [first])  # asking again gives the same candidates
    for xs in run(strategy, 6, shuffle=True):
        for x in xs:
            assert x.shape == (len(LOCUS),) and np.array_equal(LOCUS.clip(x), x)
    assert strategy.generation == 6 and strategy.best()[1] >= speed(first[0])


@pytest.mark.parametrize(("name", "extra"), variants())
def test_same_seed_same_run_other_seed_other_run(name, extra):
    a, b, c = (run(make_strategy(name, LOCUS, seed, **extra), 4) for seed in (1, 1, 2))
    assert same(a, b) and not same(a, c)


@pytest.mark.parametrize(("name", "extra"), variants())
def test_a_checkpoint_resumes_identically(name, extra):
    straight = make_strategy(name, LOCUS, 7, **extra)
    interrupted = make_strategy(name, LOCUS, 7, **extra)
    run(straight, 3)
    run(interrupted, 3)
    state = json.loads(json.dumps(interrupted.state(), allow_nan=False))  # plain JSON
    resumed = strategy_from_state(LOCUS, state)
    assert type(resumed) is type(straight) and resumed.generation == 3
    assert same(run(resumed, 4), run(straight, 4))
    assert resumed.best()[1] == straight.best()[1] and resumed.options == straight.options


@pytest.mark.parametrize("name", NAMES)
def test_states_of_other_spaces_or_strategies_are_refused(name):
    state = make_strategy(name, LOCUS, 0).state()
    other = GaitSpace("other", LOCUS.parameters[:-1])
    with pytest.raises(ValueError, match="gait space"):
        strategy_from_state(other, state)
    with pytest.raises(ValueError, match="lacks rng"):
        strategy_from_state(LOCUS, {k: v for k, v in state.items() if k != "rng"})
    with pytest.raises(ValueError, match="unknown strategy"):
        strategy_from_state(LOCUS, {**state, "strategy": "pso"})


@pytest.mark.parametrize("name", NAMES)
def test_a_bad_tell_is_refused(name):
    strategy = make_strategy(name, LOCUS, 0)
    xs = strategy.ask()
    with pytest.raises(ValueError, match="expects the"):
        strategy.tell(xs[:-1], [0.1] * (len(xs) - 1))
    with pytest.raises(ValueError, match="finite"):
        strategy.tell(xs, [float("nan")] * len(xs))
    with pytest.raises(ValueError, match="was not asked"):
        strategy.tell([x + 1e-3 for x in xs], [0.1] * len(xs))
    assert same([strategy.ask()], [xs]) and strategy.generation == 0


@pytest.mark.parametrize("name", NAMES)
def test_every_option_is_documented_and_validated(name):
    cls = STRATEGIES[name]
    assert set(OPTION_DOCS[name]) == set(cls.default_options()) and SUMMARIES[name]
    assert make_strategy(name, LOCUS, 0).options == cls.default_options()
    with pytest.raises(ValueError, match="unknown option 'nope'"):
        make_strategy(name, LOCUS, 0, nope=1)
    with pytest.raises(ValueError, match="population must be"):
        make_strategy(name, LOCUS, 0, population=0)
    with pytest.raises(ValueError, match="max_generations must be"):
        make_strategy(name, LOCUS, 0, max_generations=0)
    with pytest.raises(ValueError, match="front_x_m"):
        make_strategy(name, LOCUS, 0, initial_gait={**LOCUS.defaults, "front_x_m": 9.0})


@pytest.mark.parametrize(
    ("name", "options", "message"),
    [
        ("cmaes", {"sigma0": 0.0}, r"sigma0 must be a number in \(0.0, 1.0\], got 0.0"),
        ("cmaes", {"population": 2.5}, "population must be an integer"),
        ("cmaes", {"stds": {"nope": 1.0}}, "stds names unknown locus parameter 'nope'; known: period_s"),
        ("cmaes", {"stds": {"period_s": 0}}, r"stds\['period_s'\] must be a number in \(0.0, 10.0\], got 0"),
        ("uh_cmaes", {"stds": [1.0] * 12}, "stds must be null, a mapping of parameters to step factors or a"),
        (
            "cmaes",
            {"stds": "no/such/file.json"},
            'no/such/file.json must be a readable JSON file with a "stds"',
        ),
        ("cmaes", {"search": "period_s"}, "search must be null or a non-empty list of distinct parameter"),
        ("cmaes", {"search": []}, "search must be null or a non-empty list"),
        (
            "cmaes",
            {"search": ["period_s", "period_s"]},
            "search must be null or a non-empty list of distinct",
        ),
        ("cmaes", {"search": ["period_s", "tail_m"]}, "search names unknown locus parameter 'tail_m'; known"),
        ("kohl_stone", {"epsilon": -0.1}, "epsilon must be"),
        ("kohl_stone", {"eta": True}, "eta must be"),
        ("random", {"sampling": "gauss"}, "sampling must be one of 'uniform', 'local', got 'gauss'"),
        ("random", {"radius": 2}, "radius must be"),
    ],
)
def test_bad_option_values_say_what_is_allowed(name, options, message):
    with pytest.raises(ValueError, match=message):
        make_strategy(name, LOCUS, 0, **options)


@pytest.mark.parametrize("name", ["cmaes", "uh_cmaes"])
def test_stds_scale_each_parameters_initial_step(name, tmp_path):
    path = tmp_path / "sensitivity.json"
    path.write_text(json.dumps({"stds": STEP_FACTORS}))  # benchmarks/sensitivity.py's entry
    strategy = make_strategy(name, LOCUS, 0, population=400, sigma0=0.05, stds=str(path))
    assert strategy.options["stds"] == {n: STEP_FACTORS.get(n, 1.0) for n in LOCUS.names}  # the numbers kept
    unit = (np.array(strategy.ask()[1:400]) - LOCUS.lows) / (LOCUS.highs - LOCUS.lows)
    spread = dict(zip(LOCUS.names, unit.std(axis=0), strict=True))
    assert spread["front_lift_m"] == pytest.approx(0.05, rel=0.1)
    assert spread["period_s"] == pytest.approx(0.10, rel=0.1)
    assert spread["stride_m"] == pytest.approx(0.0125, rel=0.1)


def test_search_moves_only_the_named_parameters():
    start = {**LOCUS.defaults, "duty_factor": 0.6}
    strategy = make_strategy("cmaes", LOCUS, 2, search=SEARCHED, initial_gait=start)
    assert strategy.options["search"] == ["period_s", "stride_m", "front_height_m"]  # in the space's order
    asked = [x for xs in run(strategy, 4) for x in xs]
    moved = [n in SEARCHED for n in LOCUS.names]
    for x in asked:
        held = LOCUS.from_vector(x)
        assert all(held[n] == pytest.approx(start[n], rel=1e-12) for n in LOCUS.names if n not in SEARCHED)
    assert np.all(np.ptp(np.array(asked)[:, moved], axis=0) > 0)
    carried = strategy.carry_over()["initial_gait"]
    assert (
        carried["duty_factor"] == pytest.approx(0.6, rel=1e-12) and carried["period_s"] != start["period_s"]
    )


@pytest.mark.parametrize("name", NAMES)
def test_max_generations_stops_and_strategies_print_nothing(name, capsys):
    strategy = make_strategy(name, LOCUS, 0, max_generations=3)
    run(strategy, 3)
    assert strategy.stop()
    assert capsys.readouterr() == ("", "")


@pytest.mark.parametrize("name", NAMES)
def test_strategies_learn_a_smooth_function(name):
    strategy = make_strategy(name, LOCUS, 3)
    start = speed(strategy.ask()[0])
    run(strategy, 8 if name == "bayes" else 25)  # a GP learns in fewer trials, each costs more
    assert strategy.best()[1] > start + 0.2


def test_zero_width_parameters_stay_put():
    space = GaitSpace(
        "narrow", (Parameter("a", "m", 0.0, 1.0, 0.5, ""), Parameter("b", "m", 2.0, 2.0, 2.0, ""))
    )
    for name in NAMES:
        strategy = make_strategy(name, space, 1)
        for _ in range(3):
            xs = strategy.ask()
            assert all(x[1] == 2.0 and 0.0 <= x[0] <= 1.0 for x in xs)
            strategy.tell(xs, [float(-abs(x[0] - 0.9)) for x in xs])


def test_must_beat_is_the_ga_worst_survivor_and_none_elsewhere():
    for name in NAMES:
        strategy = make_strategy(name, LOCUS, 2, population=6)
        assert strategy.must_beat() is None
        run(strategy, 2)
        if name != "ga":
            assert strategy.must_beat() is None
    ga = make_strategy("ga", LOCUS, 2, population=6)
    run(ga, 2)
    survivors = [m.fitness for m in ga.population if m.evaluated]
    assert ga.must_beat() == min(survivors) and len(survivors) == 3
    children = ga.ask()
    ga.tell(children, [ga.must_beat()] * len(children))  # a tie keeps the survivor
    assert not any(any(np.array_equal(m.vector, c) for c in children) for m in ga.population)


def test_reevaluation_remeasures_the_best_survivors_and_averages():
    ga = make_strategy("ga", LOCUS, 5, population=6, reevaluate=2)
    assert isinstance(ga, Reevaluated) and ga.must_beat() is None
    assert len(ga.ask()) == 6  # generation 0: nothing to re-measure
    run(ga, 1)
    asked = ga.ask()
    best = sorted((m for m in ga.inner.population if m.evaluated), key=lambda m: -m.fitness)[:2]
    assert len(asked) == 3 + 2 and all(
        np.array_equal(a, m.vector) for a, m in zip(asked[3:], best, strict=True)
    )
    first = best[0].fitness
    ga.tell(asked, [-100.0, -100.0, -100.0, first - 1.0, 10.0])  # the children are eliminated
    assert ga.measurements(best[0].vector) == [first, first - 1.0]
    member = next(m for m in ga.inner.population if np.array_equal(m.vector, best[0].vector))
    assert member.fitness == pytest.approx(first - 0.5)
    with pytest.raises(ValueError, match="keeps evaluated survivors"):
        make_strategy("cmaes", LOCUS, 0, reevaluate=1)
    with pytest.raises(ValueError, match="reevaluate must be"):
        Reevaluated(make_strategy("ga", LOCUS, 0), -1)


def test_parse_options_reads_json_or_plain_words():
    assert parse_options(
        ["sigma0=0.2", "selection=rank", "avoid_duplicates=false", "max_generations=null"]
    ) == {
        "sigma0": 0.2,
        "selection": "rank",
        "avoid_duplicates": False,
        "max_generations": None,
    }
    assert parse_options(['initial_gait={"a": 1}'])["initial_gait"] == {"a": 1}
    with pytest.raises(ValueError, match="KEY=VALUE"):
        parse_options(["sigma0"])
    with pytest.raises(ValueError, match="given twice"):
        parse_options(["a=1", "a=2"])
