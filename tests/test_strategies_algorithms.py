"""The algorithms themselves: CMA-ES through pycma in the unit box, the Kohl-Stone step, random sampling."""

import json

import numpy as np
import pytest

from basestation.strategies import CMAES, UHCMAES, KohlStone, RandomSearch, strategy_from_state
from basestation.strategies.kohl_stone import adjustment
from protocol import LOCUS

UNIT_SPAN = LOCUS.highs - LOCUS.lows


def unit(vector: np.ndarray) -> np.ndarray:
    return (vector - LOCUS.lows) / UNIT_SPAN


def test_cmaes_samples_stay_in_bounds_from_a_corner_with_a_wide_step():
    corner = dict(zip(LOCUS.names, LOCUS.highs.tolist(), strict=True))
    cma = CMAES(LOCUS, 0, sigma0=1.0, initial_gait=corner, population=20)
    for _ in range(5):
        xs = cma.ask()
        assert all(np.array_equal(LOCUS.clip(x), x) for x in xs)
        assert np.ptp(np.array(xs), axis=0).min() > 0  # spread over the box, not piled on a bound
        cma.tell(xs, [-float(np.sum(unit(x))) for x in xs])


def test_cmaes_leaves_numpy_global_random_state_alone():
    before = np.random.get_state()[1].copy()
    cma = CMAES(LOCUS, 0)
    xs = cma.ask()
    cma.tell(xs, list(range(len(xs))))
    cma.ask()
    assert np.array_equal(np.random.get_state()[1], before)


def test_cmaes_maximises_and_its_step_is_a_fraction_of_the_range():
    cma = CMAES(LOCUS, 1, sigma0=0.1, population=10)
    xs = cma.ask()
    spread = np.std([unit(x) for x in xs[1:]], axis=0).mean()
    assert 0.05 < spread < 0.15 and cma.sigma == pytest.approx(0.1)
    for _ in range(15):
        xs = cma.ask()
        cma.tell(xs, [float(unit(x)[0]) for x in xs])  # reward a high first parameter
    assert unit(cma.best()[0])[0] > 0.8


def test_cmaes_refuses_a_state_that_does_not_replay():
    cma = CMAES(LOCUS, 2)
    for _ in range(2):
        xs = cma.ask()
        cma.tell(xs, [float(np.sum(x)) for x in xs])
    cma.ask()
    state = json.loads(json.dumps(cma.state()))
    state["told"][1][0] += 1.0  # a fitness that was never told
    with pytest.raises(ValueError, match="does not replay"):
        strategy_from_state(LOCUS, state)
    state["told"][1] = state["told"][1][:3]
    with pytest.raises(ValueError, match="not the population"):
        strategy_from_state(LOCUS, state)


def test_kohl_stone_adjustment_follows_the_paper():
    signs = np.array([[1, 1, 0], [-1, 0, 1], [0, -1, 1], [1, 1, 1]])
    fits = np.array([3.0, 1.0, 0.0, 2.0])
    a = adjustment(signs, fits)
    # parameter 0: Avg(+) = 2.5, Avg(0) = 0, Avg(-) = 1 -> 1.5
    # parameter 1: Avg(+) = 2.5, Avg(0) = 1, Avg(-) = 0 -> 2.5
    # parameter 2: no -eps policy -> 0
    assert a.tolist() == [1.5, 2.5, 0.0]
    # Avg(0) best: no step on that parameter
    assert adjustment(np.array([[1], [0], [-1]]), np.array([1.0, 5.0, 0.0])).tolist() == [0.0]


def test_kohl_stone_perturbs_by_epsilon_and_steps_by_eta():
    ks = KohlStone(LOCUS, 3, population=300, epsilon=0.05, eta=0.1)
    xs = ks.ask()
    start = unit(xs[0])
    assert len(xs) == 301  # generation 0 also walks the initial policy
    steps = np.round((np.array([unit(x) for x in xs[1:]]) - start) / 0.05, 9)
    assert set(np.unique(steps)) <= {-1.0, 0.0, 1.0}
    ks.tell(xs, [float(unit(x)[1] - unit(x)[2]) for x in xs])
    moved = unit(ks.policy) - start
    assert np.linalg.norm(moved) == pytest.approx(0.1) and moved[1] > 0 > moved[2]
    assert len(ks.ask()) == 300


def test_kohl_stone_stays_when_the_unperturbed_policies_are_best():
    ks = KohlStone(LOCUS, 4, population=300)
    xs = ks.ask()
    start = unit(xs[0])
    ks.tell(xs, [-float(np.abs(unit(x) - start).sum()) for x in xs])
    assert np.allclose(unit(ks.policy), start)


def test_random_search_samples_the_box_or_around_the_initial_gait():
    wide = RandomSearch(LOCUS, 0, population=200, sampling="uniform")
    points = np.array([unit(x) for x in wide.ask()[1:]])
    assert points.min() < 0.02 and points.max() > 0.98
    local = RandomSearch(LOCUS, 0, population=200, sampling="local", radius=0.1)
    start = unit(local.ask()[0])
    assert np.abs(np.array([unit(x) for x in local.ask()[1:]]) - start).max() <= 0.1 + 1e-12


def test_uh_cmaes_walks_some_samples_twice_and_widens_its_step_only_under_noise():
    """Hansen et al. 2009's measurement: re-walked samples reorder under noise (s > 0, the step grows),
    not on a noiseless function (s < 0)."""
    rng = np.random.default_rng(0)

    def smooth(x):
        return -float(np.sum(((x - LOCUS.lows) / (LOCUS.highs - LOCUS.lows) - 0.5) ** 2))

    quiet, noisy = UHCMAES(LOCUS, 1, population=8), UHCMAES(LOCUS, 1, population=8)
    plain = CMAES(LOCUS, 1, population=8)
    for _ in range(8):
        xs = quiet.ask()
        assert len(xs) == 10 and sum(any(np.array_equal(x, y) for y in xs[:8]) for x in xs[8:]) == 2
        quiet.tell(xs, [smooth(x) for x in xs])
        xs = noisy.ask()
        noisy.tell(xs, [smooth(x) + float(rng.normal(0, 1.0)) for x in xs])
        xs = plain.ask()
        plain.tell(xs, [smooth(x) + float(rng.normal(0, 1.0)) for x in xs])
    assert quiet.noise < 0 < noisy.noise
    assert noisy.sigma > plain.sigma and noisy.sigma > quiet.sigma
