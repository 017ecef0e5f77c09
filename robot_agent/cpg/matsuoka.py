"""The Matsuoka neural oscillator of seed 001 (eqs. 1-6), as a bank of oscillators stepped together.

Two neurons in mutual inhibition, each with an adaptation variable (eqs. 1-4):

    tau1 du1/dt = c - u1 - beta v1 - a [u2]+ + sum_j h_j [g_j]+
    tau2 dv1/dt = [u1]+ - v1
    tau1 du2/dt = c - u2 - beta v2 - a [u1]+ - sum_j h_j [g_j]-
    tau2 dv2/dt = [u2]+ - v2

with [u]+ = max(u, 0), [u]- = min(u, 0) (eq. 5) and the output Y = [u1]+ - [u2]+ (eq. 6). The text lost
its minus signs; they are restored so that a positive input excites neuron 1 (raising Y) and a negative one
excites neuron 2 (lowering Y), which makes eq. 7's error feedback a negative feedback.

Integration: between sign changes of u1 and u2 the equations are linear with constant inputs (inputs are
held over a step, as a robot's controller holds them over a control period), so each step is exact: the
state, augmented with the two constant drives, is multiplied by a precomputed matrix exponential of the
region (signs of u1, u2) the step starts in. The only error comes from steps in which a sign changes: one
8 ms step keeps a 2.2 Hz oscillator within 1% of its amplitude of a fine Runge-Kutta reference over ten
cycles, two 4 ms steps a 6.6 Hz one within 2% (tests/test_cpg_matsuoka.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg import expm

from sim_field.jit import njit


class CpgError(ValueError):
    """Bad oscillator or CPG settings (non-positive time constants, wrong shapes...)."""


@dataclass(frozen=True)
class Matsuoka:
    """One oscillator's constants: time constants tau1, tau2 in s, beta, a and c dimensionless."""

    tau1: float
    tau2: float
    beta: float
    a: float
    c: float

    def __post_init__(self) -> None:
        for name in ("tau1", "tau2", "c"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise CpgError(f"{name} must be a positive number, got {value!r}")
        for name in ("beta", "a"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise CpgError(f"{name} must be a non-negative number, got {value!r}")


def drives(c: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    """The constant drives (n, 2) of neurons 1 and 2: c plus the inputs h_j g_j (n, J) split by sign."""
    g = np.asarray(inputs, dtype=float)
    return np.stack([c + np.maximum(g, 0.0).sum(axis=-1), c - np.minimum(g, 0.0).sum(axis=-1)], axis=-1)


def derivative(state: np.ndarray, osc: Matsuoka, drive: np.ndarray) -> np.ndarray:
    """d(u1, u2, v1, v2)/dt, 1/s, of eqs. 1-4 for states (..., 4) and drives (..., 2)."""
    u1, u2, v1, v2 = np.moveaxis(np.asarray(state, dtype=float), -1, 0)
    p1, p2 = np.maximum(u1, 0.0), np.maximum(u2, 0.0)
    s1, s2 = np.moveaxis(np.asarray(drive, dtype=float), -1, 0)
    return np.stack(
        [
            (s1 - u1 - osc.beta * v1 - osc.a * p2) / osc.tau1,
            (s2 - u2 - osc.beta * v2 - osc.a * p1) / osc.tau1,
            (p1 - v1) / osc.tau2,
            (p2 - v2) / osc.tau2,
        ],
        axis=-1,
    )


def output(state: np.ndarray) -> np.ndarray:
    """Y = [u1]+ - [u2]+ (eq. 6) of states (..., 4)."""
    s = np.asarray(state)
    return np.maximum(s[..., 0], 0.0) - np.maximum(s[..., 1], 0.0)


@lru_cache(maxsize=64)
def _step_matrices(osc: Matsuoka, h: float) -> np.ndarray:
    """(4 regions, 4, 6): the exact step over h of (u1, u2, v1, v2) from (u1, u2, v1, v2, s1, s2),
    region r = [u1 > 0] + 2 [u2 > 0] (cached: a gait's oscillators share them)."""
    out = np.empty((4, 4, 6))
    for r in range(4):
        p1, p2 = float(r & 1), float(r >> 1)
        m = np.zeros((6, 6))
        m[0, :4] = (-1.0, -osc.a * p2, -osc.beta, 0.0)
        m[1, :4] = (-osc.a * p1, -1.0, 0.0, -osc.beta)
        m[:2] /= osc.tau1
        m[0, 4] = m[1, 5] = 1.0 / osc.tau1
        m[2, :4] = (p1 / osc.tau2, 0.0, -1.0 / osc.tau2, 0.0)
        m[3, :4] = (0.0, p2 / osc.tau2, 0.0, -1.0 / osc.tau2)
        out[r] = expm(m * h)[:4]
    return out


@njit
def observe(z: np.ndarray, which: np.ndarray, region: np.ndarray, y: np.ndarray) -> None:
    """From the states z (n, 6), into y (n,) and region (n,): the outputs (eq. 6) and the region of each
    state, which step matrix applies next (``which`` + [u1 > 0] + 2 [u2 > 0])."""
    for i in range(z.shape[0]):
        p1, p2 = max(z[i, 0], 0.0), max(z[i, 1], 0.0)
        y[i] = p1 - p2
        region[i] = which[i] + (1 if p1 > 0.0 else 0) + (2 if p2 > 0.0 else 0)


@njit
def advance(
    z: np.ndarray, matrices: np.ndarray, which: np.ndarray, region: np.ndarray, y: np.ndarray, substeps: int
) -> None:
    """``substeps`` exact steps of the states z (n, 6: u1, u2, v1, v2 and the two drives, held), in place,
    by the step matrices (regions, 4, 6) of each state's region; y and region observed after each."""
    after = np.empty(4)
    for _ in range(substeps):
        for i in range(z.shape[0]):
            m = matrices[region[i]]
            for r in range(4):
                total = 0.0
                for j in range(6):
                    total += m[r, j] * z[i, j]
                after[r] = total
            z[i, :4] = after
        observe(z, which, region, y)


@njit
def rising(z: np.ndarray, beta: float, a: float) -> bool:
    """Whether the output of an oscillator of state and drives z (6,) is rising (dY/dt >= 0)."""
    u1, u2, v1, v2, s1, s2 = z[0], z[1], z[2], z[3], z[4], z[5]
    rate = 0.0
    if u1 > 0.0:
        rate += s1 - u1 - beta * v1 - a * max(u2, 0.0)
    if u2 > 0.0:
        rate -= s2 - u2 - beta * v2 - a * max(u1, 0.0)
    return rate >= 0.0


class Bank:
    """n Matsuoka oscillators advanced together in steps of ``dt_s`` (each split into ``substeps``)."""

    def __init__(self, oscillators: list[Matsuoka], dt_s: float, substeps: int = 1) -> None:
        if not oscillators:
            raise CpgError("a bank needs at least one oscillator")
        if not (np.isfinite(dt_s) and dt_s > 0):
            raise CpgError(f"dt_s must be a positive number, got {dt_s!r}")
        if substeps < 1:
            raise CpgError(f"substeps must be at least 1, got {substeps!r}")
        self.oscillators = list(oscillators)
        self.dt_s = float(dt_s)
        self.substeps = int(substeps)
        self.c = np.array([o.c for o in oscillators])
        # step matrices of each distinct oscillator, and which of them each oscillator uses
        distinct = list(dict.fromkeys(oscillators))
        matrices = np.stack([_step_matrices(o, dt_s / substeps) for o in distinct])
        self.matrices = matrices.reshape(-1, 4, 6)  # (distinct * 4 regions, 4, 6)
        self.which = 4 * np.array([distinct.index(o) for o in oscillators], dtype=np.intp)
        self.z = np.zeros((len(oscillators), 6))  # state and the two drives (c: no input yet)
        self.z[:, 4:] = self.c[:, None]
        self.drive = self.z[:, 4:]  # (n, 2) view: the drives of neurons 1 and 2 held over the next step
        self.y = np.zeros(len(oscillators))  # the outputs of the state, eq. 6 (refilled in place)
        self.region = self.which.copy()  # of the state: which step matrix applies next

    def __len__(self) -> int:
        return len(self.oscillators)

    @property
    def state(self) -> np.ndarray:
        """(n, 4): u1, u2, v1, v2 of each oscillator (a copy)."""
        return self.z[:, :4].copy()

    @state.setter
    def state(self, value: np.ndarray) -> None:
        value = np.asarray(value, dtype=float)
        if value.shape != (len(self), 4):
            raise CpgError(f"state must have shape ({len(self)}, 4), got {value.shape}")
        self.z[:, :4] = value
        observe(self.z, self.which, self.region, self.y)

    def rising(self, i: int = 0) -> bool:
        """Whether oscillator i's output is rising (dY/dt >= 0) with its present drives: the direction that
        eqs. 8-10 need."""
        o = self.oscillators[i]
        return rising(self.z[i], o.beta, o.a)

    def step(self, inputs: np.ndarray | None = None) -> np.ndarray:
        """Advance dt_s with inputs h_j g_j (n, J) held constant (None: no input); the new outputs (n,),
        ``y`` (refilled in place)."""
        self.drive[:] = self.c[:, None] if inputs is None else drives(self.c, inputs)
        return self.advance()

    def advance(self) -> np.ndarray:
        """Advance dt_s with the drives in ``drive`` held; the new outputs (n,), ``y`` (refilled in place)."""
        advance(self.z, self.matrices, self.which, self.region, self.y, self.substeps)
        return self.y
