"""The Matsuoka oscillator (seed 001, eqs. 1-6): the exact piecewise-linear step against a fine Runge-Kutta
reference, the paper's rules hitting a requested frequency and amplitude, and clear errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_agent.cpg.coordination import upward_crossings
from robot_agent.cpg.matsuoka import Bank, CpgError, Matsuoka, derivative, drives, output
from robot_agent.cpg.rules import SHAPE_A, SHAPE_B, design, limit_cycle, rule_frequency_hz

CONTROL_PERIOD_S = 0.008


def rk4_outputs(
    osc: Matsuoka, x0: np.ndarray, duration_s: float, every_s: float, fine_s: float
) -> np.ndarray:
    """The output every every_s of a classical RK4 integration of eqs. 1-4 with step fine_s, no input
    (written out again here, in plain floats, as an independent check)."""
    t1, t2, b, a, c = osc.tau1, osc.tau2, osc.beta, osc.a, osc.c

    def f(u1, u2, v1, v2):
        p1, p2 = max(u1, 0.0), max(u2, 0.0)
        return (
            (c - u1 - b * v1 - a * p2) / t1,
            (c - u2 - b * v2 - a * p1) / t1,
            (p1 - v1) / t2,
            (p2 - v2) / t2,
        )

    x, h, per, out = tuple(float(v) for v in x0), fine_s, round(every_s / fine_s), []
    for k in range(round(duration_s / fine_s)):
        k1 = f(*x)
        k2 = f(*(xi + h / 2 * ki for xi, ki in zip(x, k1, strict=True)))
        k3 = f(*(xi + h / 2 * ki for xi, ki in zip(x, k2, strict=True)))
        k4 = f(*(xi + h * ki for xi, ki in zip(x, k3, strict=True)))
        x = tuple(
            xi + h / 6 * (q1 + 2 * q2 + 2 * q3 + q4)
            for xi, q1, q2, q3, q4 in zip(x, k1, k2, k3, k4, strict=True)
        )
        if (k + 1) % per == 0:
            out.append(max(x[0], 0.0) - max(x[1], 0.0))
    return np.array(out)


def test_the_derivative_is_eqs_1_to_4():
    osc = Matsuoka(0.1, 0.3, 2.0, 1.5, 1.0)
    d = derivative(np.array([0.4, -0.2, 0.3, 0.1]), osc, np.array([1.2, 0.9]))
    np.testing.assert_allclose(
        d,
        [
            (1.2 - 0.4 - 2.0 * 0.3) / 0.1,
            (0.9 + 0.2 - 2.0 * 0.1 - 1.5 * 0.4) / 0.1,
            (0.4 - 0.3) / 0.3,
            (0.0 - 0.1) / 0.3,
        ],
    )
    assert output(np.array([0.4, -0.2, 0.0, 0.0])) == pytest.approx(0.4)


def bank_outputs(osc: Matsuoka, x0: np.ndarray, steps: int, dt_s: float, substeps: int = 1) -> np.ndarray:
    bank = Bank([osc], dt_s, substeps)
    bank.state = np.asarray(x0)[None]
    return np.array([bank.step()[0] for _ in range(steps)])


def test_one_control_period_step_matches_a_fine_reference_over_ten_cycles():
    osc = design(2.2, 1.0)
    x0 = np.array([0.5 * osc.c, 0.0, 0.1 * osc.c, 0.0])
    duration = 10 / 2.2
    reference = rk4_outputs(osc, x0, duration, CONTROL_PERIOD_S, CONTROL_PERIOD_S / 80)
    ours = bank_outputs(osc, x0, len(reference), CONTROL_PERIOD_S)
    assert np.max(np.abs(ours - reference)) < 0.01  # 1% of the amplitude after ten cycles, one step per 8 ms
    t = np.arange(1, len(ours) + 1) * CONTROL_PERIOD_S
    f_ours = 1 / np.diff(upward_crossings(t, ours)[2:]).mean()
    f_ref = 1 / np.diff(upward_crossings(t, reference)[2:]).mean()
    assert f_ours == pytest.approx(f_ref, rel=1e-3)


def test_substeps_converge_to_the_exact_solution():
    osc = design(4.0, 1.0)
    x0 = np.array([0.5 * osc.c, 0.0, 0.1 * osc.c, 0.0])
    fine = bank_outputs(osc, x0, 500, CONTROL_PERIOD_S, substeps=64)
    errors = [np.abs(bank_outputs(osc, x0, 500, CONTROL_PERIOD_S, s) - fine).max() for s in (1, 2, 4)]
    assert errors[0] > errors[1] > errors[2]


@pytest.mark.parametrize("frequency_hz", [0.5, 1.0, 2.2, 4.0])
@pytest.mark.parametrize("amplitude", [0.3, 1.0, 2.5])
def test_the_papers_rules_give_the_requested_frequency_and_amplitude(frequency_hz, amplitude):
    osc = design(frequency_hz, amplitude)
    assert osc.beta == osc.a  # rule 1
    dt = 1 / (frequency_hz * 100)
    y = bank_outputs(osc, [0.3 * osc.c, 0.0, 0.0, 0.0], 2000, dt)
    t = np.arange(1, len(y) + 1) * dt
    crossings = upward_crossings(t, y)[5:]
    assert 1 / np.diff(crossings).mean() == pytest.approx(frequency_hz, rel=0.05)
    assert y[t > crossings[0]].max() == pytest.approx(amplitude, rel=0.05)
    assert -y[t > crossings[0]].min() == pytest.approx(amplitude, rel=0.05)


def test_the_frequency_formula_holds_for_the_chosen_shape_and_amplitude_is_proportional_to_c():
    cycle = limit_cycle()
    assert 1 / cycle.period_s == pytest.approx(rule_frequency_hz(1.0, SHAPE_B), rel=0.01)
    osc = design(1.0, 1.0)
    assert rule_frequency_hz(osc.tau1, osc.tau2) == pytest.approx(1.0, rel=0.01)
    assert design(1.0, 3.0).c == pytest.approx(3 * osc.c)
    assert design(2.0, 1.0).tau1 == pytest.approx(osc.tau1 / 2)


def test_inputs_split_by_sign_into_the_two_neurons():
    d = drives(np.array([1.0, 1.0]), np.array([[0.5, -0.2], [-0.3, 0.0]]))
    np.testing.assert_allclose(d, [[1.5, 1.2], [1.0, 1.3]])  # [g]+ into neuron 1, -[g]- into neuron 2


def test_a_large_constant_input_suppresses_the_oscillation():
    osc = design(1.0, 1.0)
    bank = Bank([osc], 0.01)
    bank.state = np.array([[0.5 * osc.c, 0.0, 0.2 * osc.c, 0.0]])
    y = np.array([bank.step(np.array([[3 * osc.c]]))[0] for _ in range(600)])
    assert np.ptp(y[300:]) < 1e-3 and y[-1] > 1.0


def test_bad_settings_are_refused_with_the_reason():
    with pytest.raises(CpgError, match="tau1 must be a positive number, got -1"):
        Matsuoka(-1, 1, 1, 1, 1)
    with pytest.raises(CpgError, match="oscillates only for a > 1 \\+ 1/b"):
        limit_cycle(1.2, 2.0)
    with pytest.raises(CpgError, match="frequency_hz must be a positive number, got 0"):
        design(0, 1.0)
    with pytest.raises(CpgError, match=r"state must have shape \(1, 4\)"):
        Bank([design(1.0, 1.0)], 0.01).state = np.zeros(4)
    assert SHAPE_A > 1 + 1 / SHAPE_B and math.isfinite(limit_cycle().amplitude)
