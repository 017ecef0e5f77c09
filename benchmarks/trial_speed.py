"""Real-time factor of a speed trial on one core: without a camera, and with vision at 30 camera frames/s.

Usage: python benchmarks/trial_speed.py [--repeats N] [--walk-s S]

The process pins itself to one CPU and asks Mesa's llvmpipe for one render thread, so the figure is what
one robot agent costs on one core. The real-time factor is simulated walking time over wall time of the
whole trial (placement, settling, gait computation and stepping included). With the camera the robot also
runs its vision and self-localisation on every frame (measure="vision"), as in an evolution.
"""

from __future__ import annotations

import argparse
import os
import statistics

os.environ.setdefault("LP_NUM_THREADS", "1")  # one llvmpipe render thread: set before any GL context

from protocol import LOCUS
from robot_agent.trial import Trial, TrialConfig

TARGETS = {0.0: 50.0, 30.0: 15.0}  # camera Hz -> real-time factor the issue asks for


def real_time_factor(camera_hz: float, repeats: int, walk_s: float) -> tuple[float, float]:
    """Median and worst real-time factor over ``repeats`` trials of the default gait walking ``walk_s``."""
    config = TrialConfig(
        course_m=10.0,
        course_half_width_m=5.0,
        time_limit_s=walk_s,
        camera_hz=camera_hz,
        measure="vision" if camera_hz > 0 else "true",
    )
    trial = Trial(config)
    trial.run(LOCUS.defaults, seed=0)  # warm up (renderer context, caches)
    factors = []
    for seed in range(repeats):
        result = trial.run(LOCUS.defaults, seed=seed)
        factors.append((result.duration_s + config.settle_s) / result.wall_s)
    return statistics.median(factors), min(factors)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--walk-s", type=float, default=10.0)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    print(f"trial real-time factor on one core ({args.repeats} trials of {args.walk_s:.0f} s, default gait)")
    print(f"{'camera':>15} {'median':>8} {'worst':>8} {'target':>8}")
    for hz, target in TARGETS.items():
        median, worst = real_time_factor(hz, args.repeats, args.walk_s)
        label = "none" if hz == 0 else f"vision {hz:.0f} Hz"
        verdict = "ok" if median >= target else "MISSED"
        print(f"{label:>15} {median:7.1f}x {worst:7.1f}x {target:7.0f}x  {verdict}")


if __name__ == "__main__":
    main()
