"""Seed 001's Fig. 18 from our biped: the Hip x, Foot x and Foot z trajectories without and with feedback
(and Hip y, where the roll feedback acts).

``write_figures(outdir, gains)`` walks the biped twice on level ground (robot_agent.biped.trial, seed 0):
with every gain 0 (no feedback: it falls, Fig. 16) and with ``gains`` (default ``WALKING``, a roll gain
that walks; pass evolved gains for the seed's GA-tuned walk), and plots the references the oscillators
give the IK each control step, in the stance ankle's frame (robot_agent.biped.gait): the stance hip's x,
the swing foot's x and height, and the pelvis's sideways sway (its y from the feet's midline, which O2
makes). Writes fig18_feedback.png (matplotlib, Agg).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from protocol import BIPED, GaitFile, ProtocolError
from robot_agent.robots import robot
from robot_agent.trial import Trial
from sim_field.biped import HIP_WIDTH

WALKING = {**BIPED.defaults, "roll_hip_y": 2.5}  # a hand-found walking gain (tests/test_biped.py)
DURATION_S = 8.0  # walk time plotted, ramp included


def trajectories(trial: Trial, gains: Mapping[str, float], seed: int = 0) -> tuple[np.ndarray, bool]:
    """((n, 5) rows of walk time s, hip x, foot x, foot z, sway (m), fell) of one DURATION_S walk of the
    biped's gains."""
    rows = []
    engine = trial.robot.engine(BIPED.kind, gains)

    def record(world, walk_time_s: float) -> None:
        pelvis, swing = engine.pelvis_m, engine.swing_m
        sway = pelvis[1] + engine.support * HIP_WIDTH / 2  # from the stance ankle to the feet's midline
        rows.append((walk_time_s, pelvis[0], swing[0], swing[2], sway))

    settings = trial.robot.settings(time_limit_s=DURATION_S, seed=seed)
    result = trial.run(engine, settings, on_control_step=record)
    return np.array(rows), result.fell


def gains_file(path: Path) -> dict[str, float]:
    """The feedback gains of a biped gait file (protocol.GaitFile); ProtocolError if it is not one."""
    gait = GaitFile.read(path, BIPED.kind)
    if gait.gait_kind != BIPED.kind:
        raise ProtocolError(f"gait file {str(path)!r} has gait_kind {gait.gait_kind!r}, not {BIPED.kind!r}")
    return BIPED.validate(gait.params)


def write_figures(outdir: Path, gains: Mapping[str, float] | None = None) -> list[Path]:
    """Write fig18_feedback.png into outdir (created if missing); its path in a list."""
    outdir.mkdir(parents=True, exist_ok=True)
    trial = Trial(robot(BIPED.kind))
    runs = [
        ("no feedback", BIPED.defaults, "tab:red"),
        ("with feedback", BIPED.validate(gains or WALKING), "tab:blue"),
    ]
    names = ("Hip x (m)", "Foot x (m)", "Foot z (m)", "Hip y, sway (m)")
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 8.5), sharex=True)
    for label, params, colour in runs:
        data, fell = trajectories(trial, params)
        text = f"{label}{' (fell)' if fell else ''}"
        for column, ax in enumerate(axes, start=1):
            ax.plot(data[:, 0], data[:, column], color=colour, lw=1.2, label=text)
            if fell:
                ax.axvline(data[-1, 0], color=colour, ls=":", lw=1)
    for ax, name in zip(axes, names, strict=True):
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title("Fig. 18: the CPG's trajectories without and with pitch and roll feedback")
    axes[-1].set_xlabel("walk time (s), 1 s ramp-in")
    path = outdir / "fig18_feedback.png"
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [path]
