"""The parameter rules of seed 001 (Sec. IV-C, after Nakanishi et al.): an oscillator of a wanted frequency
and amplitude.

1. beta = a, which makes the frequency depend on the time constants alone: F = 1 / (2 pi tau1 sqrt(b)),
   b = tau2 / tau1 (``rule_frequency_hz``);
2. the amplitude is proportional to c (the text lost its formula; eqs. 1-6 are homogeneous in u, v and c
   with no input, so the proportion is exact);
3. b is kept small, where rule 1 is accurate: a = 1.5, b = 2.1 (a near-sine; rule 1 within 0.1%).

Rules 1 and 2 are calibrated numerically, once per shape (a, b): the unit oscillator (tau1 = 1 s, c = 1)
is run to its limit cycle, giving its period and amplitude; scaling both time constants by k scales the
period by k exactly, and scaling c scales the amplitude exactly, so ``design`` hits a requested frequency
and amplitude to the accuracy of the integration. The same run gives the limit cycle by phase, which the
coordination needs (robot_agent.cpg.coordination).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from robot_agent.cpg.matsuoka import Bank, CpgError, Matsuoka, advance, output
from sim_field.jit import njit

SHAPE_A = 1.5  # inhibition a = adaptation beta
SHAPE_B = 2.1  # tau2 / tau1: just past the onset of oscillation (b > 1 / (a - 1)), a near-sine
CYCLE_SAMPLES = 512  # limit-cycle table: samples per period
_STEPS_PER_UNIT = 100  # calibration run: steps per unit of tau1 (about 1100 steps a cycle)


def rule_frequency_hz(tau1: float, tau2: float) -> float:
    """Seed 001's frequency formula with beta = a: F = 1 / (2 pi tau1 sqrt(tau2 / tau1)), Hz."""
    return 1.0 / (2.0 * math.pi * tau1 * math.sqrt(tau2 / tau1))


@dataclass(frozen=True)
class LimitCycle:
    """The unit oscillator's (tau1 = 1 s, c = 1) limit cycle: period s, amplitude, and CYCLE_SAMPLES states
    (u1, u2, v1, v2) and outputs at time phases 2 pi k / CYCLE_SAMPLES (0: the upward zero crossing)."""

    a: float
    b: float
    period_s: float
    amplitude: float
    states: np.ndarray
    outputs: np.ndarray


@njit
def _run(z: np.ndarray, matrices: np.ndarray, which: np.ndarray, region: np.ndarray, y: np.ndarray, n: int):
    """The states (n, 4) of a one-oscillator bank's next n steps (Bank.advance's arrays), drives held."""
    states = np.empty((n, 4))
    for k in range(n):
        advance(z, matrices, which, region, y, 1)
        states[k] = z[0, :4]
    return states


@lru_cache(maxsize=8)
def limit_cycle(a: float = SHAPE_A, b: float = SHAPE_B) -> LimitCycle:
    """Run the unit oscillator of shape (a, b) to its limit cycle and tabulate one period (cached)."""
    if not a > 1.0 + 1.0 / b:
        raise CpgError(
            f"a Matsuoka oscillator with beta = a oscillates only for a > 1 + 1/b, got a={a}, b={b}"
        )
    dt = 1.0 / _STEPS_PER_UNIT
    bank = Bank([Matsuoka(1.0, b, a, a, 1.0)], dt, substeps=1)
    bank.state = np.array([[0.5, 0.0, 0.2, 0.0]])
    estimate = 2.0 * math.pi * math.sqrt(b)  # rule 1 with tau1 = 1
    n = int(16 * estimate / dt)
    bank.drive[:] = bank.c[:, None]  # no input
    states = _run(bank.z, bank.matrices, bank.which, bank.region, bank.y, n)
    y = output(states)
    up = np.flatnonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))
    if len(up) < 12:
        raise CpgError(f"the unit oscillator of shape a={a}, b={b} did not settle into oscillation")
    # crossing times, interpolated; the last ten periods are the limit cycle
    t_up = (up + y[up] / (y[up] - y[up + 1]) + 1.0) * dt
    period = float(np.mean(np.diff(t_up[-11:])))
    t_states = (np.arange(n) + 1.0) * dt
    t_table = t_up[-11] + period * np.arange(CYCLE_SAMPLES) / CYCLE_SAMPLES
    table = np.stack([np.interp(t_table, t_states, states[:, i]) for i in range(4)], axis=-1)
    outputs = output(table)
    amplitude = float(np.max(y[up[-11] :]))
    return LimitCycle(a, b, period, amplitude, table, outputs)


def design(frequency_hz: float, amplitude: float, a: float = SHAPE_A, b: float = SHAPE_B) -> Matsuoka:
    """An oscillator of frequency_hz (Hz) and output amplitude by the rules: beta = a, tau2 = b tau1, tau1
    from the frequency and c from the amplitude, both calibrated on the unit limit cycle."""
    if not (math.isfinite(frequency_hz) and frequency_hz > 0):
        raise CpgError(f"frequency_hz must be a positive number, got {frequency_hz!r}")
    if not (math.isfinite(amplitude) and amplitude > 0):
        raise CpgError(f"amplitude must be a positive number, got {amplitude!r}")
    cycle = limit_cycle(a, b)
    tau1 = 1.0 / (frequency_hz * cycle.period_s)
    return Matsuoka(tau1=tau1, tau2=b * tau1, beta=a, a=a, c=amplitude / cycle.amplitude)
