"""Coordination (seed 001, eqs. 7-11): the phase difference of a coordinated oscillator converges to the
desired one within three cycles, for the same and for twice the main frequency; without coordination a
disturbance shifts it for good, with coordination it comes back."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_agent.cpg.coordination import (
    CoordinatedCpg,
    PhaseMap,
    Target,
    estimate_phase,
    phase_difference,
    reference_phase,
    selection,
)
from robot_agent.cpg.matsuoka import CpgError
from robot_agent.cpg.rules import design, limit_cycle

DT_S = 0.008
MAIN_HZ = 1.0


def run(cpg: CoordinatedCpg, duration_s: float, disturb=None):
    """(t, outputs) of a CPG stepped for duration_s; disturb(t) -> the oscillators' external inputs."""
    t = np.arange(1, round(duration_s / DT_S) + 1) * DT_S
    out = np.empty((t.size, len(cpg.bank)))
    ext = np.zeros(len(cpg.bank))
    for i, ti in enumerate(t):
        ext[:] = disturb(ti) if disturb else 0.0
        out[i] = cpg.step(ext)
    return t, out


def pair(ratio: float, desired: float, k: float = 1.0) -> CoordinatedCpg:
    return CoordinatedCpg(
        design(MAIN_HZ, 1.0), [(design(ratio * MAIN_HZ, 1.0), Target(ratio, desired))], k=k, dt_s=DT_S
    )


def wrapped(angle):
    return np.angle(np.exp(1j * np.asarray(angle)))


def test_the_phase_estimate_is_eqs_8_to_10():
    amp = 2.0
    x = np.array([0.0, 1.0, 2.0, 1.0, 0.0, -2.0, -3.0, 2.5])
    rising = np.array([True, True, True, False, False, False, True, True])
    expected = [
        0.0,
        math.pi / 6,
        math.pi / 2,
        5 * math.pi / 6,
        math.pi,
        3 * math.pi / 2,
        3 * math.pi / 2,
        math.pi / 2,
    ]
    np.testing.assert_allclose(estimate_phase(x, rising, amp), expected, atol=1e-12)


def test_reference_phase_and_selection_are_eqs_11_and_7():
    assert reference_phase(1.0, 2.0, 0.5) == pytest.approx(2.5)
    assert reference_phase(3 * math.pi, 1.0, math.pi) == pytest.approx(0.0)
    assert reference_phase(5 * math.pi, 0.5, 0.0) == pytest.approx(0.5 * math.pi)  # unwrapped main phase
    g1, g2 = selection(np.array([0.5, -0.25]), 2.0)
    np.testing.assert_allclose(g1, [1.0, 0.0])
    np.testing.assert_allclose(g2, [0.0, -0.5])


def test_the_phase_map_inverts_the_limit_cycle():
    pm = PhaseMap(limit_cycle())
    theta = np.linspace(0, 2 * math.pi, 50, endpoint=False)
    y = pm.inverse(theta)
    rising = pm.inverse(theta + 1e-3) >= y
    np.testing.assert_allclose(wrapped(pm.uniform(estimate_phase(y, rising, 1.0)) - theta), 0.0, atol=0.03)


@pytest.mark.parametrize("ratio", [1.0, 2.0])
@pytest.mark.parametrize("desired", [math.pi / 2, math.pi])
@pytest.mark.parametrize("start_off", [1.0, 2.5, -2.0])
def test_coordination_reaches_the_desired_phase_difference_within_three_cycles(ratio, desired, start_off):
    cpg = pair(ratio, desired)
    cpg.start(0.0, [desired + start_off])
    t, out = run(cpg, 8.0 / MAIN_HZ)
    times, diff = phase_difference(t, out[:, 0], out[:, 1], 1.0 / (ratio * MAIN_HZ))
    after = times >= 3.0 / MAIN_HZ  # three cycles of the main (the slower) oscillator
    assert after.sum() >= 4
    assert np.all(np.abs(wrapped(diff[after] - desired)) < 0.1)


def disturbed(coordinate: bool):
    """Phase differences (desired pi/2, 1:2) before and after a 0.5 s external input into the target."""
    cpg = pair(2.0, math.pi / 2)
    cpg.start(0.0)
    cpg.coordinated = coordinate
    c = cpg.bank.c[0]

    def push(ti):
        return np.array([0.0, 1.5 * c]) if 4.0 <= ti < 4.5 else np.zeros(2)

    t, out = run(cpg, 12.0, disturb=push)
    times, diff = phase_difference(t, out[:, 0], out[:, 1], 0.5)
    return wrapped(diff[times < 4.0] - math.pi / 2), wrapped(diff[times >= 4.5 + 3.0] - math.pi / 2)


def test_without_coordination_a_disturbance_shifts_the_phase_difference_for_good():
    before, after = disturbed(coordinate=False)
    assert np.all(np.abs(before) < 0.05)  # free oscillators of 1:2 keep their relation until disturbed
    assert np.all(np.abs(after) > 0.3)


def test_with_coordination_the_phase_difference_recovers_within_three_cycles():
    before, after = disturbed(coordinate=True)
    assert np.all(np.abs(before) < 0.1) and np.all(np.abs(after) < 0.1)


def test_a_main_oscillator_coordinates_any_number_of_others():
    desired = [0.5, 1.5, math.pi, 4.0, 5.5]
    main = design(MAIN_HZ, 1.0)
    cpg = CoordinatedCpg(main, [(main, Target(1.0, d)) for d in desired], k=1.5, dt_s=DT_S)
    cpg.start(0.0, [0.0] * len(desired))
    t, out = run(cpg, 6.0)
    for i, d in enumerate(desired, start=1):
        times, diff = phase_difference(t, out[:, 0], out[:, i], 1.0)
        assert np.all(np.abs(wrapped(diff[times >= 3.0] - d)) < 0.1)


def test_oscillators_of_different_shapes_are_refused():
    with pytest.raises(CpgError, match="must share one shape"):
        CoordinatedCpg(design(1.0, 1.0), [(design(1.0, 1.0, a=2.0), Target(1.0, 0.0))], k=1.0, dt_s=DT_S)
