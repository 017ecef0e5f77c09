"""The seed-000 GA: its operators against eqs. 1 and 2, the Fig. 4 flow, determinism and checkpointing."""

import copy
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from basestation.strategies import STRATEGIES, PaperGA, make_strategy, strategy_from_state
from basestation.strategies.paper_ga import crossover, mutate
from protocol import LOCUS, GaitSpace, Parameter


@st.composite
def spaces(draw: st.DrawFn) -> GaitSpace:
    """Random spaces of 1-6 parameters, some of zero width."""
    params = []
    for i in range(draw(st.integers(1, 6))):
        low = draw(st.floats(-100, 100))
        width = draw(st.sampled_from([0.0, 1e-3, 1.0]) | st.floats(0, 50))
        frac = draw(st.floats(0, 1))
        params.append(Parameter(f"p{i}", "1", low, low + width, low + frac * width, ""))
    return GaitSpace("test", tuple(params))


@st.composite
def space_and_vectors(draw: st.DrawFn, count: int = 1) -> tuple[GaitSpace, list[np.ndarray]]:
    """A random space and `count` vectors within its bounds."""
    space = draw(spaces())
    span = space.highs - space.lows
    fracs = [np.array([draw(st.floats(0, 1)) for _ in range(len(space))]) for _ in range(count)]
    return space, [space.clip(space.lows + f * span) for f in fracs]


def speed(vector: np.ndarray) -> float:
    """A smooth stand-in fitness: higher towards the upper bounds of LOCUS."""
    return float(-np.sum(((vector - LOCUS.highs) / (LOCUS.highs - LOCUS.lows)) ** 2))


def run(ga: PaperGA, generations: int) -> list[list[np.ndarray]]:
    asked = []
    for _ in range(generations):
        xs = ga.ask()
        asked.append(xs)
        ga.tell(xs, [speed(x) for x in xs])
    return asked


@settings(max_examples=60, deadline=None)
@given(space_and_vectors(), st.floats(0.01, 1), st.floats(0, 1), st.integers(0, 2**32))
def test_mutation_follows_eq1(sv, a, gene_prob, seed):
    space, (g,) = sv
    lows, highs = space.lows, space.highs
    rng = np.random.default_rng(seed)
    twin = copy.deepcopy(rng)
    out = mutate(g, lows, highs, a, rng, gene_prob)
    chosen = twin.random(len(g)) < gene_prob
    theta = twin.integers(0, 2, size=len(g)) * 2.0 - 1.0
    expected = np.clip(
        g + np.where(chosen, theta * twin.random(len(g)) * a * (highs - lows), 0.0), lows, highs
    )
    np.testing.assert_array_equal(out, expected)
    assert np.all((lows <= out) & (out <= highs))
    assert np.all(np.abs(out - g) <= a * (highs - lows) + 1e-9 * (1 + np.abs(g)))
    assert np.all(out[~chosen] == g[~chosen])


@settings(max_examples=60, deadline=None)
@given(space_and_vectors(count=2), st.floats(0, 1), st.integers(0, 2**32), st.booleans())
def test_crossover_follows_eq2(svs, delta_max, seed, per_gene):
    space, (f, m) = svs
    lows, highs = space.lows, space.highs
    rng = np.random.default_rng(seed)
    twin = copy.deepcopy(rng)
    child = crossover(f, m, lows, highs, delta_max, rng, per_gene)
    size = len(f) if per_gene else None
    w, delta = twin.random(size), twin.uniform(0.0, delta_max, size)
    np.testing.assert_array_equal(child, np.clip(f * w + m * (1 - w) + (f - m) * delta, lows, highs))
    assert np.all((lows <= child) & (child <= highs))
    # Unclipped genes lie between m and f + (f - m) delta_max: at t in [0, 1 + delta_max] from m to f,
    # one t for the whole child (on the line through the parents) unless per gene.
    free = (np.abs(f - m) > 1e-6 * (1 + np.abs(f))) & (lows < child) & (child < highs)
    ts = (child[free] - m[free]) / (f[free] - m[free])
    assert np.all((ts >= -1e-6) & (ts <= 1 + delta_max + 1e-6))
    if ts.size and not per_gene:
        assert np.ptp(ts) < 1e-5


def test_initial_population_is_the_default_gait_and_its_mutants():
    ga = PaperGA(LOCUS, seed=3)
    asked = ga.ask()
    default = LOCUS.to_vector(LOCUS.defaults)
    assert len(asked) == 10
    np.testing.assert_array_equal(asked[0], default)
    span = LOCUS.highs - LOCUS.lows
    for x in asked[1:]:
        assert np.all(x != default), "mutant_gene_prob=1 mutates every gene"
        assert np.all(np.abs(x - default) <= 0.2 * span + 1e-12)
    assert [m.origin for m in ga.population] == ["initial"] + ["mutant"] * 9
    assert ga.best() is None and ga.generation == 0


def test_initial_gait_option_seeds_generation_zero():
    start = dict(LOCUS.defaults, period_s=0.4)
    ga = PaperGA(LOCUS, seed=0, initial_gait=start)
    assert ga.ask()[0][LOCUS.names.index("period_s")] == 0.4
    assert ga.options["initial_gait"] == LOCUS.validate(start)


def test_fig4_flow_survivors_kept_only_children_asked():
    ga = PaperGA(LOCUS, seed=7)
    xs = ga.ask()
    ga.tell(xs, [speed(x) for x in xs])
    for generation in range(1, 8):
        members = ga.population
        survivors = [m for m in members if m.evaluated]
        children = ga.ask()
        assert ga.generation == generation
        assert len(survivors) == 5 and len(children) == ga.n_children == round(0.5 * 10)
        assert [m.fitness for m in survivors] == sorted((m.fitness for m in survivors), reverse=True)
        for c in children:
            assert not any(np.array_equal(c, m.vector) for m in survivors), "a survivor was asked again"
        ga.tell(children, [speed(c) for c in children])
        # The survivors of the next generation come from the fully evaluated population, fitness unchanged.
        before = {m.vector.tobytes(): m.fitness for m in survivors}
        before.update({c.tobytes(): speed(c) for c in children})
        best5 = sorted(before.values(), reverse=True)[:5]
        kept = [m for m in ga.population if m.evaluated]
        assert [m.fitness for m in kept] == best5
        assert all(before[m.vector.tobytes()] == m.fitness for m in kept)
    assert [row["evaluations"] for row in ga.history] == [10] + [5] * 7
    assert ga.best()[1] == ga.history[-1]["best"]
    assert all(r["worst"] <= r["mean"] <= r["best"] for r in ga.history)


def between(c: np.ndarray, f: np.ndarray, m: np.ndarray, delta_max: float, one_t: bool) -> bool:
    """Whether each gene of c is m + t (f - m) with t in [0, 1 + delta_max] (one t for all if one_t),
    ignoring genes clipped to a bound."""
    same = np.abs(f - m) <= 1e-12
    if not np.allclose(c[same], f[same], rtol=0, atol=1e-12):
        return False
    free = ~same & (LOCUS.lows < c) & (c < LOCUS.highs)
    ts = (c[free] - m[free]) / (f[free] - m[free])
    in_range = ts.size > 0 and bool(np.all((ts >= -1e-9) & (ts <= 1 + delta_max + 1e-9)))
    return in_range and (not one_t or np.ptp(ts) < 1e-9)


@pytest.mark.parametrize("interpolation", ["gene", "child"])
def test_crossover_children_lie_between_survivor_pairs(interpolation):
    ga = PaperGA(LOCUS, seed=11, r_c=1.0, r_mut=0.0, delta_max=0.3, interpolation=interpolation)
    run(ga, 1)
    survivors = [m.vector for m in ga.population if m.evaluated]  # best first: survivors[i] fitter for i < j
    pairs = [(i, j) for i in range(5) for j in range(i + 1, 5)]
    one_t = interpolation == "child"
    for member in ga.population[5:]:
        assert member.origin == "crossover"
        assert any(between(member.vector, survivors[i], survivors[j], 0.3, one_t) for i, j in pairs)
    if not one_t:  # per gene, a child is (almost surely) off every line through two survivors
        child = ga.population[5].vector
        assert not any(between(child, survivors[i], survivors[j], 0.3, True) for i, j in pairs)


def test_non_crossover_children_are_mutants_of_one_survivor():
    ga = PaperGA(LOCUS, seed=5, r_c=0.0)
    run(ga, 1)
    survivors = [m.vector for m in ga.population[:5]]
    span = LOCUS.highs - LOCUS.lows
    for member in ga.population[5:]:
        assert member.origin == "mutant"
        assert any(
            np.all(member.vector != s) and np.all(np.abs(member.vector - s) <= 0.2 * span + 1e-12)
            for s in survivors
        )


def test_duplicate_avoidance_changes_one_gene_of_a_copy():
    ga = PaperGA(LOCUS, seed=5, r_c=0.0, mutant_gene_prob=0.0)
    run(ga, 1)
    vectors = [m.vector for m in ga.population]
    for i, v in enumerate(vectors):
        assert not any(np.array_equal(v, w) for w in vectors[:i])
        if i >= 5:  # a copy of one survivor with exactly one gene changed
            assert min(np.sum(v != s) for s in vectors[:5]) == 1
    plain = PaperGA(LOCUS, seed=5, r_c=0.0, mutant_gene_prob=0.0, avoid_duplicates=False)
    run(plain, 1)
    survivors = [m.vector for m in plain.population[:5]]
    assert all(any(np.array_equal(c, s) for s in survivors) for c in plain.ask())


@settings(max_examples=25, deadline=None)
@given(spaces(), st.integers(0, 2**32), st.sampled_from(["uniform", "rank"]), st.sampled_from([0.05, 1.0]))
def test_every_asked_vector_is_within_bounds(space, seed, selection, gene_prob):
    ga = PaperGA(space, seed, population=6, a=1.0, r_mut=0.5, selection=selection, mutant_gene_prob=gene_prob)
    rng = np.random.default_rng(seed)
    for _ in range(4):
        xs = ga.ask()
        for x in xs:
            assert x.shape == (len(space),) and np.all((space.lows <= x) & (x <= space.highs))
        ga.tell(xs, rng.normal(size=len(xs)).tolist())


def test_same_seed_same_run_other_seed_other_run():
    a, b, c = PaperGA(LOCUS, 42), PaperGA(LOCUS, 42), PaperGA(LOCUS, 43)
    ra, rb, rc = run(a, 5), run(b, 5), run(c, 5)
    assert all(
        np.array_equal(x, y) for gx, gy in zip(ra, rb, strict=True) for x, y in zip(gx, gy, strict=True)
    )
    assert not np.array_equal(ra[0][1], rc[0][1])


@pytest.mark.parametrize("options", [{}, {"selection": "rank", "mutant_gene_prob": 0.05, "population": 7}])
def test_state_round_trip_mid_run_continues_identically(options):
    ga = make_strategy("ga", LOCUS, 9, **options)
    run(ga, 3)
    pending = ga.ask()
    state = json.loads(json.dumps(ga.state()))  # must survive checkpoint.json
    resumed = strategy_from_state(LOCUS, state)
    assert isinstance(resumed, PaperGA) and resumed.generation == ga.generation == 3
    assert all(np.array_equal(x, y) for x, y in zip(resumed.ask(), pending, strict=True))
    assert resumed.history == ga.history and resumed.options == ga.options
    for x, y in zip(run(ga, 4), run(resumed, 4), strict=True):
        assert all(np.array_equal(p, q) for p, q in zip(x, y, strict=True))
    assert ga.state() == resumed.state()


def test_from_state_refuses_other_space_or_strategy():
    state = PaperGA(LOCUS, 1).state()
    other = GaitSpace("locus", LOCUS.parameters[:-1])
    with pytest.raises(ValueError, match="differs from"):
        PaperGA.from_state(other, state)
    with pytest.raises(ValueError, match="unknown strategy 'cma'"):
        strategy_from_state(LOCUS, {**state, "strategy": "cma"})
    with pytest.raises(ValueError, match="must hold 10 members"):
        PaperGA.from_state(LOCUS, {**state, "members": state["members"][:3]})
    with pytest.raises(ValueError, match="lacks rng"):
        PaperGA.from_state(LOCUS, {k: v for k, v in state.items() if k != "rng"})


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"r_os": 1.5}, r"r_os must be in \(0, 1\), got 1.5"),
        ({"population": 1}, "population must be an integer >= 2, got 1"),
        ({"population": 2.5}, "population must be an integer"),
        ({"r_os": 0.01}, "at least one survivor and one child"),
        ({"r_os": 0.95}, "at least one survivor and one child"),
        ({"r_mut": -0.1}, r"r_mut must be in \[0, 1\], got -0.1"),
        ({"a": 0}, r"a must be in \(0, 1\], got 0"),
        ({"r_c": float("nan")}, "r_c must be in"),
        ({"delta_max": 2}, "delta_max must be in"),
        ({"selection": "best"}, "selection must be one of 'uniform', 'rank', got 'best'"),
        ({"mutant_gene_prob": 1.5}, r"mutant_gene_prob must be in \[0, 1\], got 1.5"),
        ({"avoid_duplicates": "yes"}, "avoid_duplicates must be true or false"),
        ({"max_generations": 0}, "max_generations must be None or an integer >= 1"),
        (
            {"initial_gait": dict(LOCUS.defaults, period_s=3.0)},
            r"period_s must be in \[0.25, 1.0\] s, got 3.0",
        ),
        ({"colour": "red"}, "unknown option 'colour' for strategy 'ga'; known: population"),
    ],
)
def test_bad_options_are_refused_clearly(options, message):
    with pytest.raises(ValueError, match=message):
        make_strategy("ga", LOCUS, 0, **options)


def test_unknown_strategy_and_bad_seed():
    assert next(iter(STRATEGIES)) == "ga" and STRATEGIES["ga"] is PaperGA  # the default comes first
    with pytest.raises(ValueError, match="unknown strategy 'pso'; known: ga"):
        make_strategy("pso", LOCUS, 0)
    with pytest.raises(ValueError, match="seed must be a non-negative integer, got -1"):
        make_strategy("ga", LOCUS, -1)


def test_bad_tell_is_refused_and_changes_nothing():
    ga = PaperGA(LOCUS, 2)
    xs = ga.ask()
    good = [speed(x) for x in xs]
    cases = [
        (xs[:9], good[:9], "expects the 10 vectors returned by ask"),
        (xs, good[:9], "got 10 vectors but 9 fitnesses"),
        (xs, [*good[:9], float("nan")], "fitness 9 must be a finite number, got nan"),
        (xs, [*good[:9], True], "fitness 9 must be a finite number"),
        ([*xs[:9], xs[0]], good, "vector 9 was not asked, or was told twice"),
        ([*xs[:9], xs[9] + 1e-3], good, "vector 9 was not asked"),
        ([*xs[:9], xs[9][:3]], good, r"vector 9 has shape \(3,\), expected \(12,\)"),
    ]
    for vectors, fitnesses, message in cases:
        with pytest.raises(ValueError, match=message):
            ga.tell(vectors, fitnesses)
    assert ga.generation == 0 and len(ga.ask()) == 10
    ga.tell(xs[::-1], good[::-1])  # any order is fine
    assert ga.generation == 1 and ga.best()[1] == max(good)


def test_stop_population_and_best_are_read_only_views():
    ga = PaperGA(LOCUS, 4, max_generations=2)
    assert not PaperGA(LOCUS, 4).stop()
    run(ga, 1)
    assert not ga.stop()
    run(ga, 1)
    assert ga.stop()
    with pytest.raises(ValueError):
        ga.population[0].vector[0] = 1.0
    vector, fitness = ga.best()
    vector[0] = 123.0
    assert ga.best()[0][0] != 123.0
    assert fitness == max(m.fitness for m in ga.population if m.evaluated)
