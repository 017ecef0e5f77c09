"""Seed 001's figures from our oscillators: ``write_figures(outdir)`` writes them as PNGs (matplotlib, Agg).

- fig02: entrainment to a sinusoidal input (top) and suppression by a large constant input (bottom);
- fig04: an oscillator following a sensory input through its error (Fig. 3's structure) while K is on;
- fig05: the same with a triangular, a square and a small constant input;
- fig07: two oscillators of the same frequency and different initial phase, the second coordinated (eq. 7);
- fig08: oscillators of frequencies 1:2 keeping a desired phase difference (eqs. 8-11);
- fig10, fig11: two oscillators (1:2) whose sum is the target trajectory, disturbed by an external input,
  without and with coordination.
Oscillators are designed by the paper's rules (robot_agent.cpg.rules) with unit amplitude.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from robot_agent.cpg.coordination import (
    CoordinatedCpg,
    Target,
    estimate_phase,
    phase_difference,
    selection,
)
from robot_agent.cpg.matsuoka import Bank, Matsuoka
from robot_agent.cpg.rules import design

DT_S = 0.002
K_ON = (2.0, 6.0)  # s: when K is switched on in Figs. 4-5 (the text's "between 2 and 6 seconds")
DISTURBANCE = (4.0, 4.6)  # s: the external input of Figs. 10-11
SMALL_CONSTANT = 0.1  # the small constant input of Fig. 5 (0 is a fixed point of the oscillator)
SUM_PHASE = math.pi / 2  # desired phase difference of O2 to O1 in Figs. 10-11


def _times(duration_s: float) -> np.ndarray:
    return np.arange(1, round(duration_s / DT_S) + 1) * DT_S


def driven(osc: Matsuoka, inputs: Callable[[float, float], float], duration_s: float) -> tuple:
    """(t, Y) of one oscillator whose input g(t, Y) enters as h_j g_j (eqs. 1-4), from a point near its
    limit cycle."""
    bank = Bank([osc], DT_S)
    bank.state = np.array([[0.5 * osc.c, 0.0, 0.2 * osc.c, 0.0]])
    t = _times(duration_s)
    y = np.empty_like(t)
    for i, ti in enumerate(t):
        g = inputs(ti, float(bank.y[0]))
        y[i] = bank.step(np.array([[g]]))[0]
    return t, y


def following(osc: Matsuoka, signal: Callable[[float], float], k: float, duration_s: float) -> tuple:
    """(t, Y, s) of an oscillator fed the error e = s - Y through the selection functions (eq. 7, Fig. 3),
    with K on only during K_ON."""
    bank = Bank([osc], DT_S)
    bank.state = np.array([[0.5 * osc.c, 0.0, 0.2 * osc.c, 0.0]])
    t = _times(duration_s)
    y, s = np.empty_like(t), np.array([signal(ti) for ti in t])
    for i, ti in enumerate(t):
        gain = k if K_ON[0] <= ti < K_ON[1] else 0.0
        g1, g2 = selection(s[i] - bank.y, gain)
        y[i] = bank.step(np.stack([g1, g2], axis=-1))[0]
    return t, y, s


def coordinated(
    cpg: CoordinatedCpg,
    duration_s: float,
    on_s: float = 0.0,
    disturbance: Callable[[float], float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(t, outputs (n, 1 + targets)) of a coordinated CPG, coordination on from on_s, the external input
    disturbance(t) (the same for every oscillator) added through g_j."""
    t = _times(duration_s)
    out = np.empty((t.size, len(cpg.bank)))
    external = np.zeros(len(cpg.bank))
    for i, ti in enumerate(t):
        cpg.coordinated = ti >= on_s
        external[:] = disturbance(ti) if disturbance is not None else 0.0
        out[i] = cpg.step(external)
    return t, out


def _shade(ax, span: tuple[float, float], label: str) -> None:
    ax.axvspan(*span, color="0.9", zorder=0, label=label)


def fig02(path: Path) -> None:
    osc = design(1.0, 1.0)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    f_in = 1.3
    t, y = driven(osc, lambda ti, _: 0.5 * math.sin(2 * math.pi * f_in * ti), 12.0)
    free_t, free_y = driven(osc, lambda *_: 0.0, 12.0)
    top.plot(t, 0.5 * np.sin(2 * math.pi * f_in * t), "C1--", lw=1, label=f"input, {f_in} Hz")
    top.plot(free_t, free_y, color="0.6", lw=1, label="free oscillator, 1.0 Hz")
    top.plot(t, y, "C0", label="output, entrained")
    top.set_title("Entrainment: the output locks onto a sinusoidal input")
    big = 3.0 * osc.c
    t, y = driven(osc, lambda ti, _: big if 4.0 <= ti < 8.0 else 0.0, 12.0)
    _shade(bottom, (4.0, 8.0), f"constant input {big:.1f}, 4-8 s\n(3 times the tonic drive c)")
    bottom.plot(t, y, "C0", label="output")
    bottom.set_title("Suppression: a large constant input stops the oscillation")
    bottom.set_xlabel("time (s)")
    for ax in (top, bottom):
        ax.set_ylabel("Y")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)  # beside the traces, not on them
    _save(fig, path)


def _triangle(f: float) -> Callable[[float], float]:
    return lambda t: 2.0 / math.pi * math.asin(math.sin(2 * math.pi * f * t))


def _square(f: float) -> Callable[[float], float]:
    return lambda t: 0.8 if math.sin(2 * math.pi * f * t) >= 0 else -0.8


def fig04(path: Path) -> None:
    osc = design(1.0, 1.0)
    fig, ax = plt.subplots(figsize=(8, 3.2))
    t, y, s = following(osc, lambda t: 0.7 * math.sin(2 * math.pi * 0.6 * t + 1.0), 3.0, 10.0)
    _shade(ax, K_ON, "K = 3")
    ax.plot(t, s, "C1--", label="sensory input (0.6 Hz)")
    ax.plot(t, y, "C0", label="oscillator output (1.0 Hz free)")
    ax.set(
        title="Oscillator fed its error to the input: it follows while K is on", xlabel="time (s)", ylabel="Y"
    )
    ax.legend(loc="upper right", fontsize=8)
    _save(fig, path)


def fig05(path: Path) -> None:
    osc = design(1.0, 1.0)
    inputs = [
        ("triangular wave", _triangle(0.5)),
        ("square wave", _square(0.5)),
        (f"small constant {SMALL_CONSTANT}", lambda _: SMALL_CONSTANT),
    ]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, (name, signal) in zip(axes, inputs, strict=True):
        t, y, s = following(osc, signal, 3.0, 10.0)
        _shade(ax, K_ON, "K = 3")
        ax.plot(t, s, "C1--", label=name)
        ax.plot(t, y, "C0", label="output")
        ax.set_ylabel("Y")
        ax.legend(loc="upper right", fontsize=8)
    axes[0].set_title("Oscillator following different sensory inputs while K is on")
    axes[-1].set_xlabel("time (s)")
    _save(fig, path)


def _phase_panel(ax, t, out, period_s: float, desired: float, on_s: float) -> None:
    tm, d = phase_difference(t, out[:, 0], out[:, 1], period_s)
    ax.plot(
        tm, np.degrees(np.angle(np.exp(1j * d))), "ko-", ms=3, label="phase of O2 at O1's upward crossings"
    )
    ax.axhline(np.degrees(desired), color="C2", ls="--", label=f"desired {np.degrees(desired):.0f} deg")
    ax.axvline(on_s, color="0.5", lw=0.8)
    ax.set(xlabel="time (s)", ylabel="phase (deg)", ylim=(-185, 185), yticks=range(-180, 181, 90))
    ax.legend(loc="upper right", fontsize=8)


def fig07(path: Path) -> None:
    osc = design(1.0, 1.0)
    cpg = CoordinatedCpg(osc, [(osc, Target(1.0, 0.0))], k=1.0, dt_s=DT_S)
    cpg.start(0.0, [2.2])
    t, out = coordinated(cpg, 8.0, on_s=2.0)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    top.plot(t, out[:, 0], "C0", label="O1 (reference)")
    top.plot(t, out[:, 1], "C3", label="O2 (coordinated from 2 s)")
    top.axvline(2.0, color="0.5", lw=0.8)
    top.set(title="Same frequency, different initial phase: O2 converges to O1", ylabel="Y")
    top.legend(loc="upper right", fontsize=8)
    _phase_panel(bottom, t, out, 1.0, 0.0, 2.0)
    _save(fig, path)


def fig08(path: Path) -> None:
    main, fast = design(0.5, 1.0), design(1.0, 1.0)
    desired = math.pi / 2
    cpg = CoordinatedCpg(main, [(fast, Target(2.0, desired))], k=1.0, dt_s=DT_S)
    cpg.start(0.0, [desired + 2.5])
    t, out = coordinated(cpg, 12.0, on_s=4.0)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    top.plot(t, out[:, 0], "C0", label="O1 (main, 0.5 Hz)")
    top.plot(t, out[:, 1], "C3", label="O2 (1.0 Hz, coordinated from 4 s)")
    top.axvline(4.0, color="0.5", lw=0.8)
    top.set(title="Different frequencies: O2 keeps a desired phase difference to O1", ylabel="Y")
    top.legend(loc="upper right", fontsize=8)
    _phase_panel(bottom, t, out, 1.0, desired, 4.0)
    _save(fig, path)


def sum_trajectory(coordinate: bool, duration_s: float = 12.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, outputs (n, 2), target sum) of Figs. 10-11: O1 at 0.5 Hz, O2 at 1 Hz with a desired phase
    difference of pi/2 to it, an external input of 1.5 c into both during DISTURBANCE. The target sum is
    O1 plus the O2 that O1's present phase asks for (eq. 11 and Inv): the trajectory's intended shape."""
    main, fast = design(0.5, 1.0), design(1.0, 1.0)
    cpg = CoordinatedCpg(main, [(fast, Target(2.0, SUM_PHASE))], k=1.0, dt_s=DT_S)
    cpg.start(0.0)
    push = 1.5 * main.c
    t, out = coordinated(
        cpg,
        duration_s,
        on_s=0.0 if coordinate else math.inf,
        disturbance=lambda ti: push if DISTURBANCE[0] <= ti < DISTURBANCE[1] else 0.0,
    )
    rising = np.gradient(out[:, 0]) >= 0
    phase = cpg.map.uniform(estimate_phase(out[:, 0], rising, cpg.amplitude[0]))
    target = out[:, 0] + cpg.amplitude[1] * cpg.map.inverse(2.0 * phase + SUM_PHASE)
    return t, out, target


def _fig_sum(path: Path, coordinate: bool) -> None:
    t, out, target = sum_trajectory(coordinate)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    _shade(top, DISTURBANCE, "external input")
    top.plot(t, target, color="0.6", lw=2.5, label="target trajectory")
    top.plot(t, out.sum(axis=1), "C3", lw=1.2, label="O1 + O2")
    state = (
        "with coordination: the shape recovers" if coordinate else "no coordination: the shape stays changed"
    )
    top.set(title=f"Sum of two oscillators (1:2), {state}", ylabel="Y")
    top.legend(loc="upper right", fontsize=8)
    _shade(bottom, DISTURBANCE, "")
    _phase_panel(bottom, t, out, 1.0, SUM_PHASE, 0.0 if coordinate else math.nan)
    _save(fig, path)


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


FIGURES: dict[str, Callable[[Path], None]] = {
    "fig02_entrainment_suppression.png": fig02,
    "fig04_following_input.png": fig04,
    "fig05_input_types.png": fig05,
    "fig07_same_frequency.png": fig07,
    "fig08_different_frequencies.png": fig08,
    "fig10_sum_without_coordination.png": lambda p: _fig_sum(p, False),
    "fig11_sum_with_coordination.png": lambda p: _fig_sum(p, True),
}


def write_figures(outdir: Path) -> list[Path]:
    """Write every figure into outdir (created if missing); the paths written."""
    outdir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, draw in FIGURES.items():
        draw(outdir / name)
        paths.append(outdir / name)
    return paths
