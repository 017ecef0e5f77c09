"""How well the robot measures its own speed with its camera: vision-measured against true speed.

Usage: python benchmarks/vision_accuracy.py [--seed N]

Runs a fixed set of locus gaits from slow to fast (the default gait and variations of it, gaits that crab
sideways or turn, gaits that wobble, and fast gaits the paper's GA evolved) through the standard vision
trial, and prints per gait the speed the robot measured from its own position estimates, the ground-truth
speed over the same interval, the error, and how far the robot drifted sideways. The time limit and the
course width are generous (40 s, 1.2 m either side) so that the slow and the crabbing gaits walk the whole
course too: every gait counts. Targets (issue "vision based speed"): median absolute error <= 3%,
worst <= 8%. The signed error's median and mean are printed too: vision's bias, which the absolute
error hides.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics

import numpy as np

from protocol import LOCUS
from robot_agent.robots import robot
from robot_agent.trial import Trial

D = LOCUS.defaults

# (label, changes to the default gait)
GAITS: list[tuple[str, dict[str, float]]] = [
    ("default", {}),
    ("slow short steps", {"stride_m": 0.03}),
    ("slow long period", {"period_s": 0.7}),
    ("slow, low lift", {"stride_m": 0.04, "front_lift_m": 0.01, "rear_lift_m": 0.01}),
    ("period 0.6", {"period_s": 0.6}),
    ("stride 0.05", {"stride_m": 0.05}),
    ("stride 0.075", {"stride_m": 0.075}),
    ("duty 0.42", {"duty_factor": 0.42}),
    ("duty 0.6", {"duty_factor": 0.6}),
    ("high front", {"front_height_m": 0.115}),
    ("low rear", {"rear_height_m": 0.09}),
    ("crab and turn: rear feet wide", {"front_y_m": -0.005, "rear_y_m": 0.025}),
    ("veer: front feet wide", {"front_y_m": 0.03, "rear_y_m": 0.0}),
    ("feet far apart", {"front_x_m": 0.04, "rear_x_m": -0.04}),
    ("lifts unequal", {"front_lift_m": 0.01, "rear_lift_m": 0.035}),
    ("wobble: high lift, square locus", {"front_lift_m": 0.045, "rear_lift_m": 0.045, "locus_shape": 1.0}),
    ("wobble: short duty, high lift", {"duty_factor": 0.38, "front_lift_m": 0.04, "rear_lift_m": 0.04}),
    ("wobble: fast period, long stride", {"period_s": 0.35, "stride_m": 0.07}),
    # five fast gaits the paper's GA evolved (best of five seeds of benchmarks/ga_choices.py)
    (
        "evolved 0.59",
        LOCUS.from_vector(
            np.array([0.25, 0.067, 0.013, 0.002, -0.014, 0.002, -0.003, 0.002, 0.13, 0.119, 0.35, 1.0])
        ),
    ),
    (
        "evolved 0.48",
        LOCUS.from_vector(
            np.array([0.361, 0.094, 0.014, 0.048, -0.001, -0.026, 0.025, 0.0, 0.127, 0.11, 0.431, 0.185])
        ),
    ),
    (
        "evolved 0.48b",
        LOCUS.from_vector(
            np.array([0.322, 0.063, 0.027, 0.006, -0.015, -0.02, 0.002, 0.007, 0.122, 0.1, 0.35, 0.327])
        ),
    ),
    (
        "evolved 0.47",
        LOCUS.from_vector(
            np.array([0.25, 0.057, 0.013, 0.023, -0.014, -0.03, 0.03, 0.016, 0.121, 0.094, 0.35, 0.0])
        ),
    ),
    (
        "evolved 0.45",
        LOCUS.from_vector(
            np.array([0.286, 0.079, 0.014, 0.011, -0.029, -0.046, 0.005, -0.001, 0.119, 0.094, 0.446, 0.528])
        ),
    ),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    ers7 = robot("ers7")
    trial = Trial(ers7, layout=dataclasses.replace(ers7.layout, half_width_m=1.2 * ers7.scale))
    settings = ers7.settings("vision", time_limit_s=40.0, seed=args.seed)  # the 2 m vision course
    errors = []
    print(f"{'gait':36} {'vision cm/s':>11} {'true cm/s':>10} {'error':>7} {'drift cm':>8}  outcome")
    for label, changes in GAITS:
        params = dict(D, **changes)
        drift = []

        def track(world, _t, drift=drift):
            drift.append(world.true_pose().y_m)

        result = trial.walk("locus", params, settings, on_control_step=track)
        outcome = result.cut_reason or "completed"
        error = (
            (result.speed_m_s - result.true_speed_m_s) / result.true_speed_m_s
            if result.true_speed_m_s
            else 0.0
        )
        errors.append(error)
        print(
            f"{label:36} {100 * result.speed_m_s:11.1f} {100 * result.true_speed_m_s:10.1f} "
            f"{100 * error:6.1f}% {100 * (drift[-1] - drift[0]):8.1f}  {outcome}"
        )
    absolute = [abs(e) for e in errors]
    print(
        f"\n{len(GAITS)} gaits; absolute error: median "
        f"{100 * statistics.median(absolute):.1f}% (target <= 3%), "
        f"worst {100 * max(absolute):.1f}% (target <= 8%); signed error (vision's bias): median "
        f"{100 * statistics.median(errors):+.1f}%, mean {100 * statistics.mean(errors):+.1f}%"
    )


if __name__ == "__main__":
    main()
