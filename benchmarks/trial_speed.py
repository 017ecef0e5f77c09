"""Real-time factor of a speed trial on one core: no camera, the head camera at 30 Hz, and vision at 30 Hz.

Usage: python benchmarks/trial_speed.py [--repeats N] [--walk-s S]

The process pins itself to one CPU (Mesa's llvmpipe renders in the calling thread: sim_field's default
LP_NUM_THREADS=0), so the figure is what one robot agent costs on one core. The real-time factor is
simulated walking time over wall time of the whole trial (placement, settling, gait computation and
stepping included). "camera 30 Hz" renders the
noisy head-camera frames only (the cost of seeing); "vision 30 Hz" also runs the robot's vision and
self-localisation on every frame and measures the speed with them (measure="vision"), as in an evolution.

Besides the wall-clock factor, the factor per CPU second of the process (all its threads) is printed: on a
machine that is busy with other work the wall-clock figure drops, while the CPU figure stays close to what
a core of its own would give (a little pessimistic: caches are shared).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

from protocol import LOCUS
from robot_agent.robots import robot
from robot_agent.trial import Trial
from sim_field.camera import HeadCamera

# (label, camera Hz, the robot's vision on, real-time factor the issues ask for)
MODES = (
    ("no camera", 0.0, False, 50.0),
    ("camera 30 Hz", 30.0, False, 15.0),
    ("vision 30 Hz", 30.0, True, 15.0),
)


class _CameraOnly:
    """Renders the (noisy) head camera at a rate and does nothing with the frames: rendering's own cost."""

    def __init__(self, trial: Trial, hz: float) -> None:
        self.camera = HeadCamera(trial.world)
        self.every = max(1, round(1.0 / (hz * trial.control_period_s)))
        self.step = 0

    def __call__(self, world, walk_time_s) -> None:
        if self.step % self.every == 0:
            self.camera.frame()
        self.step += 1


def real_time_factor(camera_hz: float, vision: bool, repeats: int, walk_s: float) -> dict[str, float]:
    """Median and worst real-time factor (wall clock) and the median per CPU second, over ``repeats``
    trials of the default gait walking ``walk_s``."""
    ers7 = robot("ers7")
    settings = ers7.settings("vision" if vision else "true", course_m=10.0, time_limit_s=walk_s)
    trial = Trial(ers7, layout=dataclasses.replace(ers7.layout, half_width_m=5.0 * ers7.scale))
    hook = _CameraOnly(trial, camera_hz) if camera_hz > 0 and not vision else None
    trial.walk("locus", LOCUS.defaults, settings, on_control_step=hook)  # warm up (renderer, caches)
    factors, per_cpu = [], []
    for seed in range(repeats):
        cpu_s = time.process_time()
        result = trial.walk("locus", LOCUS.defaults, settings.replace(seed=seed), on_control_step=hook)
        cpu_s = time.process_time() - cpu_s
        simulated_s = result.duration_s + trial.layout.settle_s
        factors.append(simulated_s / result.wall_s)
        per_cpu.append(simulated_s / cpu_s)
    return {"median": statistics.median(factors), "worst": min(factors), "cpu": statistics.median(per_cpu)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--walk-s", type=float, default=10.0)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    print(f"trial real-time factor on one core ({args.repeats} trials of {args.walk_s:.0f} s, default gait)")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"{'mode':>15} {'median':>8} {'worst':>8} {'per CPU s':>10} {'target':>8}")
    for label, hz, vision, target in MODES:
        f = real_time_factor(hz, vision, args.repeats, args.walk_s)
        verdict = "ok" if f["median"] >= target else "MISSED"
        print(
            f"{label:>15} {f['median']:7.1f}x {f['worst']:7.1f}x {f['cpu']:9.1f}x {target:7.0f}x  {verdict}"
        )


if __name__ == "__main__":
    main()
