"""Coordination of Matsuoka oscillators by error feedback (seed 001, Sec. III, eqs. 7-11).

A target oscillator is given a reference output; the error e = reference - output is fed back through the
selection functions g1 = K max(e, 0) into neuron 1 and g2 = K min(e, 0) into neuron 2 (eq. 7), so the target
is pulled onto the reference. The reference comes from a main oscillator: its phase is estimated from its
output and direction (eqs. 8-10), converted to the target's frequency and shifted by the desired phase
difference (eq. 11), and mapped back to an output by the inverse function ("Inv"), so that every target
keeps its phase relation to the main oscillator, whatever its frequency, and recovers it after a
disturbance.

Phase: eqs. 8-10 give the phase as arcsin(x / Amp), folded into [0, 2 pi) by the direction. On a Matsuoka
limit cycle (not a sine) that phase does not advance uniformly in time, so it is mapped through the limit
cycle (``PhaseMap``) onto the time phase, 2 pi times the fraction of a period since the upward zero
crossing; eq. 11 and Inv then work in time phase, and Inv gives the target's own limit-cycle output, "the
same type of oscillator output as the target".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robot_agent.cpg.matsuoka import Bank, CpgError, Matsuoka, derivative, rising
from robot_agent.cpg.rules import LimitCycle, limit_cycle
from sim_field.jit import njit

TWO_PI = 2.0 * math.pi
C, AMPLITUDE, RATIO, DESIRED, K, BETA, A = range(
    7
)  # rows of CoordinatedCpg.targets, one column per oscillator


def estimate_phase(x: np.ndarray, rising: np.ndarray, amplitude: float | np.ndarray) -> np.ndarray:
    """Phase in [0, 2 pi) of outputs x of amplitude Amp and direction (eqs. 8-10): g(x) = arcsin(x / Amp)
    clipped to [-pi/2, pi/2] (eq. 9), then mod(g, 2 pi) while rising and pi - g while falling (eq. 10)."""
    g = np.arcsin(np.clip(np.asarray(x, dtype=float) / amplitude, -1.0, 1.0))
    return np.where(rising, np.mod(g, TWO_PI), math.pi - g)


def reference_phase(main_phase: np.ndarray, ratio: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """Eq. 11: the target's reference phase mod(F2/F1 * Phi1, 2 pi) + Phi_d, wrapped into [0, 2 pi), for the
    main oscillator's phase Phi1 (unwrapped, so that a ratio below 1 stays continuous), ratio F2/F1."""
    return np.mod(np.asarray(ratio) * main_phase + np.asarray(desired), TWO_PI)


def selection(error: np.ndarray, k: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """The selection functions of eq. 7: (g1, g2) = (K max(e, 0), K min(e, 0))."""
    e = np.asarray(error, dtype=float)
    return k * np.maximum(e, 0.0), k * np.minimum(e, 0.0)


class PhaseMap:
    """Between a limit cycle's estimated phase (eqs. 8-10), its time phase and its output (Inv)."""

    def __init__(self, cycle: LimitCycle) -> None:
        n = len(cycle.outputs)
        self.cycle = cycle
        self.time_phase = TWO_PI * np.arange(n + 1) / n
        osc = Matsuoka(1.0, cycle.b, cycle.a, cycle.a, 1.0)
        du = derivative(cycle.states, osc, np.ones((n, 2)))
        rising = (cycle.states[:, 0] > 0) * du[:, 0] - (cycle.states[:, 1] > 0) * du[:, 1] >= 0.0
        est = estimate_phase(cycle.outputs, rising, cycle.amplitude)
        est = np.unwrap(est)  # starts near 0 (the upward crossing), ends near 2 pi
        est = np.maximum.accumulate(est - est[0]) + np.arange(n) * 1e-12  # strictly increasing
        self.estimated = np.append(est, TWO_PI)
        self.unit_output = np.append(cycle.outputs, cycle.outputs[0]) / cycle.amplitude
        self.table = np.stack(
            [self.estimated, self.time_phase, self.unit_output]
        )  # as ``coordinate`` takes it

    def uniform(self, estimated: np.ndarray | float) -> np.ndarray:
        """Time phase in [0, 2 pi) of an estimated phase (eqs. 8-10) on the limit cycle."""
        return np.mod(np.interp(np.mod(estimated, TWO_PI), self.estimated, self.time_phase), TWO_PI)

    def inverse(self, phase: np.ndarray | float) -> np.ndarray:
        """Inv: the limit cycle's output at a time phase, for unit amplitude."""
        return np.interp(np.mod(phase, TWO_PI), self.time_phase, self.unit_output)

    def state(self, phase: float, c: float) -> np.ndarray:
        """The state (u1, u2, v1, v2) at a time phase on the limit cycle of an oscillator of tonic input c."""
        n = len(self.cycle.outputs)
        k = np.mod(phase, TWO_PI) / TWO_PI * n
        i = int(k) % n
        w = k - int(k)
        return c * ((1.0 - w) * self.cycle.states[i] + w * self.cycle.states[(i + 1) % n])


@dataclass(frozen=True)
class Target:
    """A coordinated oscillator: its frequency ratio F / F_main and desired phase difference, rad."""

    ratio: float
    desired_phase: float


@njit
def interp(x: float, xp: np.ndarray, fp: np.ndarray) -> float:
    """np.interp of one x in increasing xp (numba's allocates; this one does not)."""
    j = np.searchsorted(xp, x, side="right") - 1
    if j < 0:
        return fp[0]
    if j >= xp.size - 1:
        return fp[-1]
    if xp[j] == x:
        return fp[j]
    return (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]) * (x - xp[j]) + fp[j]


@njit
def track_main(z0: np.ndarray, y0: float, beta: float, a: float, phase_map: np.ndarray, track: np.ndarray):
    """The main oscillator's time phase (eqs. 8-10 through the phase map), unwrapped, rad, from its state
    and drives z0 (6,) and output y0 of unit amplitude; ``track`` (3,): the cycles counted, the last
    wrapped phase and the unwrapped phase, updated; ``phase_map`` (3, m): PhaseMap.table."""
    g = math.asin(min(max(y0, -1.0), 1.0))
    estimated = g % TWO_PI if rising(z0, beta, a) else math.pi - g
    est, time_phase = phase_map[0], phase_map[1]
    phase = interp(estimated, est, time_phase) % TWO_PI
    if phase - track[1] < -math.pi:
        track[0] += 1.0
    elif phase - track[1] > math.pi:
        track[0] -= 1.0
    track[1] = phase
    track[2] = TWO_PI * track[0] + phase
    return track[2]


@njit
def coordinate(
    z: np.ndarray,
    y: np.ndarray,
    targets: np.ndarray,
    phase_map: np.ndarray,
    track: np.ndarray,
    external: np.ndarray,
    coordinated: bool,
) -> None:
    """Eqs. 7-11: the drives of the oscillators (z (n, 6) columns 4, 5) from their outputs y (n,), the main
    oscillator's phase (``track_main``, which updates ``track``) and each oscillator's external input h g
    (n,). ``targets`` (7, n): rows C, AMPLITUDE, RATIO (F / F_main), DESIRED (phase difference) and K (these
    three for the targets, columns 1..n), BETA and A (the main oscillator's shape, column 0). Each input is
    split by sign (eqs. 1-4); for the error, with K >= 0, that is eq. 7's selection: neuron 1 gets
    g1 = max(K e, 0) = K max(e, 0), neuron 2 gets -g2 = -K min(e, 0)."""
    c, amplitude = targets[C], targets[AMPLITUDE]
    main_phase = track_main(z[0], y[0] / amplitude[0], targets[BETA, 0], targets[A, 0], phase_map, track)
    for i in range(z.shape[0]):
        e = 0.0
        if coordinated and i > 0:  # K e, e = reference - output, the reference Inv of eq. 11's phase
            phase = (targets[RATIO, i] * main_phase + targets[DESIRED, i]) % TWO_PI
            reference = amplitude[i] * interp(phase, phase_map[1], phase_map[2])
            e = targets[K, i] * (reference - y[i])
        g = external[i]
        # neuron 1: c + [e]+ + [g]+ = c + (e + g + |e| + |g|) / 2; neuron 2: c - [e]- - [g]- likewise
        z[i, 4] = c[i] + (0.5 * e + 0.5 * g + 0.5 * abs(e) + 0.5 * abs(g))
        z[i, 5] = c[i] + (-0.5 * e - 0.5 * g + 0.5 * abs(e) + 0.5 * abs(g))


class CoordinatedCpg:
    """A main oscillator (index 0) coordinating any number of targets (indices 1..n) by eqs. 7-11.

    All oscillators share the limit-cycle shape of ``robot_agent.cpg.rules`` (a, b); frequencies and
    amplitudes come from ``rules.design``. ``k`` (per target or one for all) scales the error feedback.
    """

    def __init__(
        self,
        main: Matsuoka,
        targets: Sequence[tuple[Matsuoka, Target]],
        k: float | Sequence[float],
        dt_s: float,
        substeps: int = 1,
    ) -> None:
        oscillators = [main, *(o for o, _ in targets)]
        shapes = {(o.a, o.beta, round(o.tau2 / o.tau1, 9)) for o in oscillators}
        if len(shapes) != 1 or main.a != main.beta:
            raise CpgError(
                f"coordinated oscillators must share one shape with beta = a, got {sorted(shapes)}"
            )
        self.cycle = limit_cycle(main.a, main.tau2 / main.tau1)
        self.map = PhaseMap(self.cycle)
        self.bank = Bank(oscillators, dt_s, substeps)
        self.frequency_hz = np.array([1.0 / (o.tau1 * self.cycle.period_s) for o in oscillators])
        self.amplitude = np.array([o.c * self.cycle.amplitude for o in oscillators])
        self.ratio = self.frequency_hz[1:] / self.frequency_hz[0]
        self.desired = np.array([t.desired_phase for _, t in targets], dtype=float)
        self.k = np.broadcast_to(np.asarray(k, dtype=float), self.ratio.shape).copy()
        if not np.all(np.isfinite(self.k) & (self.k >= 0)):
            raise CpgError(f"k must be finite and non-negative, got {k!r}")
        self.coordinated = True
        self.targets = t = np.zeros((7, len(oscillators)))  # ``coordinate``'s
        t[C], t[AMPLITUDE], t[RATIO, 1:], t[DESIRED, 1:], t[K, 1:] = (
            self.bank.c,
            self.amplitude,
            self.ratio,
            self.desired,
            self.k,
        )
        t[BETA], t[A] = main.beta, main.a
        self.track = np.zeros(3)  # cycles of the main oscillator, its last wrapped and its unwrapped phase
        self.external = np.zeros(len(oscillators))  # each oscillator's external input h g

    @property
    def main_phase(self) -> float:
        """The unwrapped time phase of the main oscillator, rad."""
        return float(self.track[2])

    def start(self, main_phase: float = 0.0, target_phases: Sequence[float] | None = None) -> None:
        """Put every oscillator on its limit cycle: the main one at main_phase (rad), the targets at the
        given phases or, by default, at their reference phases (already coordinated)."""
        wrapped = main_phase % TWO_PI
        self.track[:] = (0.0, wrapped, wrapped)
        phases = (
            reference_phase(wrapped, self.ratio, self.desired) if target_phases is None else target_phases
        )
        c = self.bank.c
        self.bank.state = np.stack(
            [self.map.state(p, c[i]) for i, p in enumerate([wrapped, *np.asarray(phases)])]
        )

    def step(self, external: np.ndarray | None = None) -> np.ndarray:
        """Advance one step with one external input h g (n + 1,) per oscillator (None: those in
        ``external``, which a caller may fill in place); the new outputs (n + 1,), ``bank.y`` (refilled in
        place). With ``coordinated`` False the targets get no error feedback, only the external input."""
        if external is not None:
            self.external[:] = external
        bank = self.bank
        coordinate(bank.z, bank.y, self.targets, self.map.table, self.track, self.external, self.coordinated)
        return bank.advance()


def kernel_arguments(cpg: CoordinatedCpg | None, caller: str) -> tuple:
    """What an engine's compiled step hands ``coordinate`` of its CPG: the targets, the phase map's table,
    the track, the external inputs and whether coordinated; CpgError if the engine's start() has not made
    the CPG yet (``caller``: the method that needs it)."""
    if cpg is None:
        raise CpgError(f"start() must be called before {caller}()")
    return cpg.targets, cpg.map.table, cpg.track, cpg.external, cpg.coordinated


def upward_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Times (s) at which y crosses zero upwards, interpolated between samples."""
    y = np.asarray(y, dtype=float)
    k = np.flatnonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))
    return t[k] + (t[k + 1] - t[k]) * y[k] / (y[k] - y[k + 1])


def phase_difference(
    t: np.ndarray, y_main: np.ndarray, y_target: np.ndarray, target_period_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """(times s, phase differences rad): the target's phase, 2 pi times the fraction of its period since its
    last upward crossing, at each upward crossing of the main oscillator; for a target of an integer number
    of times the main frequency this is eq. 11's Phi_d once coordinated."""
    main = upward_crossings(t, y_main)
    target = upward_crossings(t, y_target)
    main = main[main > target[0]] if len(target) else main[:0]
    last = target[np.searchsorted(target, main) - 1]
    return main, np.mod(TWO_PI * (main - last) / target_period_s, TWO_PI)
